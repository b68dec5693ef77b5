# marrt-server replicas. Sized from marrt-load on a 2-core machine (README, "marrt-load"): about
# 0.25 cores per 640x480 30 fps pose-only session, 4 such sessions per 2 cores within the 50 ms
# p99 target; admission control (--max-cpu-load 0.9, the entrypoint's) refuses the rest with
# RESOURCE_EXHAUSTED, and the HorizontalPodAutoscaler (hpa.yaml) adds pods before that.
#
# Stopping a pod: the preStop hook starts the drain (SIGTERM to the server: health NOT_SERVING, so
# the readiness probe takes the pod out of the Service and the Ingress; every open stream gets a
# DrainNotice; new streams are refused with UNAVAILABLE) and waits for the server to exit; clients
# reconnect through the Ingress to another pod. terminationGracePeriodSeconds covers the drain's
# grace (--shutdown-grace-s 10), the 2 s the server then gives the last streams, and a margin.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: marrt-server
  labels:
    app.kubernetes.io/name: marrt-server
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: marrt-server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: marrt-server
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      terminationGracePeriodSeconds: 30
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: marrt-server
          image: marrt:dev  # built by deploy/Dockerfile; push it to your registry and name it here
          imagePullPolicy: IfNotPresent
          # The replica's --server-id is its host name: the pod's name.
          args:
            - --max-sessions
            - "8"
            - --shutdown-grace-s
            - "10"
            - --log-format
            - json
          env:
            - name: MARRT_DRAIN_WAIT_S
              value: "14"
            # Mesa keeps a shader cache under $HOME; the root filesystem is read-only.
            - name: XDG_CACHE_HOME
              value: /tmp/cache
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9464
            - name: http
              containerPort: 8080
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 1
            failureThreshold: 30
          readinessProbe:
            grpc:
              port: 50051  # service "": NOT_SERVING from the drain on
            periodSeconds: 2
            failureThreshold: 1
            timeoutSeconds: 2
          livenessProbe:
            grpc:
              port: 50051
              service: liveness  # SERVING while the server runs, through the drain too
            periodSeconds: 10
            failureThreshold: 3
            timeoutSeconds: 3
          lifecycle:
            preStop:
              exec:
                command: ["marrt-entrypoint", "drain"]
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 3Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
