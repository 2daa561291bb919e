# 4 workers x 5 M hexes x 150 B = 3 GB at the peak, plus 8 queued or running requests of at
# most 64 MiB and the process: 4 GiB. One core per worker. The TLS and token Secrets are
# required here: the overlay's args read them (kustomization.yaml).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: hexmesh
spec:
  replicas: 3
  template:
    spec:
      containers:
        - name: hexmesh-server
          resources:
            requests:
              cpu: "4"
              memory: 4Gi
            limits:
              memory: 4Gi
      volumes:
        - name: tls
          secret:
            secretName: hexmesh-tls
            optional: false
        - name: auth
          secret:
            secretName: hexmesh-auth
            optional: false
