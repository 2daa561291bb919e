# Headless: DNS returns every ready pod's address, so gRPC clients balance calls themselves
# (`dns:///hexmesh.NAMESPACE.svc.cluster.local:50051` with the round_robin policy). A normal
# ClusterIP Service would balance connections, not calls: gRPC keeps one HTTP/2 connection,
# and every call would go to one pod. Draining or unready pods drop out of DNS.
apiVersion: v1
kind: Service
metadata:
  name: hexmesh
spec:
  clusterIP: None
  publishNotReadyAddresses: false
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
    - name: metrics
      port: 9090
      targetPort: metrics
      protocol: TCP
      appProtocol: http
