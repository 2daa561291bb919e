# hexmesh-server pods.
#
# Budgets and resources (keep them together when an overlay changes either):
# - a pod meshes HEXMESH_MAX_CONCURRENT calls at once, each at most HEXMESH_MAX_ELEMENTS
#   hexes; HEXMESH_MAX_QUEUED more wait, and past that a call gets RESOURCE_EXHAUSTED at
#   once, so that a client can try another replica;
# - CPU: meshing a call keeps about one core busy, so request one core per worker;
# - memory: a call needs about 150 bytes per hex at its peak (measured: 2.9 M hexes meshed in
#   about 330 MB), so 2 workers x 5 M hexes x 150 B = 1.5 GB, plus the queued requests (at
#   most HEXMESH_MAX_REQUEST_BYTES each) and the process itself: a 2.5 GiB limit. A pod over
#   its limit is killed with every call on it, so keep the limit above the budget.
# - terminationGracePeriodSeconds: the server drains for HEXMESH_GRACE_SECONDS after SIGTERM
#   (NOT_SERVING, calls in flight finish, then exit 0); give it that, the preStop pause and a
#   margin. HEXMESH_GRACE_SECONDS must be at least the longest call the budgets allow
#   (a 5 M-hex call streams about 300 MB; allow for slow clients).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: hexmesh
spec:
  replicas: 2
  revisionHistoryLimit: 5
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    spec:
      terminationGracePeriodSeconds: 150
      automountServiceAccountToken: false
      enableServiceLinks: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: hexmesh
              app.kubernetes.io/component: mesh-server
      containers:
        - name: hexmesh-server
          image: hexmesh
          imagePullPolicy: IfNotPresent
          # The image's ENTRYPOINT is tini -- hexmesh-server; these args replace its CMD.
          args:
            - --listen
            - 0.0.0.0:50051
            - --metrics-listen
            - 0.0.0.0:9090
            - --max-concurrent
            - $(HEXMESH_MAX_CONCURRENT)
            - --max-queued
            - $(HEXMESH_MAX_QUEUED)
            - --max-elements
            - $(HEXMESH_MAX_ELEMENTS)
            - --max-request-bytes
            - $(HEXMESH_MAX_REQUEST_BYTES)
            - --grace-seconds
            - $(HEXMESH_GRACE_SECONDS)
            - --log-level
            - $(HEXMESH_LOG_LEVEL)
            - --log-json
            # Connections close after this age (GOAWAY), so clients re-resolve the headless
            # Service and spread over pods added since; calls in flight get the grace.
            - --max-connection-age-seconds
            - $(HEXMESH_MAX_CONNECTION_AGE_SECONDS)
            - --max-connection-age-grace-seconds
            - $(HEXMESH_MAX_CONNECTION_AGE_GRACE_SECONDS)
            # Plaintext grpc.health.v1 only, no token: the kubelet's gRPC probes speak
            # plaintext, so they stay on this port when 50051 serves TLS.
            - --health-listen
            - 0.0.0.0:8081
            # TLS and the token (the example overlay turns them on; README.md, "TLS and tokens"):
            #   --tls-cert /etc/hexmesh/tls/tls.crt --tls-key /etc/hexmesh/tls/tls.key
            #   --tls-client-ca /etc/hexmesh/tls/ca.crt   (mutual TLS)
            #   --auth-token-file /etc/hexmesh/auth/token
          envFrom:
            - configMapRef:
                name: hexmesh-server-flags
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9090
              protocol: TCP
            - name: health
              containerPort: 8081
              protocol: TCP
          resources:
            requests:
              cpu: "2"
              memory: 2560Mi
              ephemeral-storage: 64Mi
            limits:
              memory: 2560Mi
              ephemeral-storage: 256Mi
          # grpc.health.v1 on the plaintext health port: "" is the whole server,
          # hexmesh.v1.MeshService the meshing service; both turn NOT_SERVING when the server
          # drains. Health is answered on gRPC's own threads, so a pod busy meshing still answers.
          startupProbe:
            grpc:
              port: 8081
            periodSeconds: 1
            failureThreshold: 30
          livenessProbe:
            grpc:
              port: 8081
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          readinessProbe:
            grpc:
              port: 8081
              service: hexmesh.v1.MeshService
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 1
            successThreshold: 1
          lifecycle:
            # Let the endpoints and the clients' DNS drop this pod before the server stops
            # taking calls (SIGTERM comes after the pause).
            preStop:
              sleep:
                seconds: 5
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            runAsNonRoot: true
            privileged: false
            capabilities:
              drop:
                - ALL
          volumeMounts:
            - name: tmp
              mountPath: /tmp
            - name: tls
              mountPath: /etc/hexmesh/tls
              readOnly: true
            - name: auth
              mountPath: /etc/hexmesh/auth
              readOnly: true
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
        # TLS material (kubernetes.io/tls: tls.crt, tls.key, plus ca.crt for mutual TLS) and
        # the bearer token, made outside the repository (README.md, "Deployment"). Optional
        # here, where no flag reads them; an overlay that passes --tls-* or --auth-token-file
        # makes them required (a pod would otherwise start without them and exit 2).
        - name: tls
          secret:
            secretName: hexmesh-tls
            optional: true
            defaultMode: 0440
        - name: auth
          secret:
            secretName: hexmesh-auth
            optional: true
            defaultMode: 0440
            items:
              - key: token
                path: token
