# telar: the cloth simulation server, as replicas behind one Service.
# Each replica holds its sessions in memory; ids carry the replica's name (the pod's
# name) and each replica advertises its pod address, so requests reach the replica
# that holds the session (docs/deploy.md).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: telar
  labels:
    app.kubernetes.io/name: telar
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: telar
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: telar
    spec:
      # SIGTERM ends every session as interrupted, with whole recordings, in well
      # under a second; the grace period is room to spare.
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
        - name: telar
          image: telar:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve", "--addr", "0.0.0.0:8080"]
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          env:
            - name: TELAR_REPLICA
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: POD_IP
              valueFrom:
                fieldRef:
                  fieldPath: status.podIP
            - name: TELAR_ADVERTISE_URL
              value: "http://$(POD_IP):8080"
            # Host names clients use besides pod IPs (which are always answered):
            # the Service's names. Add an ingress host here (docs/limits.md).
            - name: POD_NAMESPACE
              valueFrom:
                fieldRef:
                  fieldPath: metadata.namespace
            - name: TELAR_ALLOW_HOSTS
              value: "telar,telar.$(POD_NAMESPACE),telar.$(POD_NAMESPACE).svc,telar.$(POD_NAMESPACE).svc.cluster.local"
            # Every ready replica's address, from the headless Service.
            - name: TELAR_PEERS
              value: "dns:telar-peers:8080"
            - name: TELAR_DATA_DIR
              value: /data
            - name: TELAR_MAX_SESSIONS
              value: "32"
            - name: RUST_LOG
              value: info
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
            limits:
              cpu: "4"
              memory: 2Gi
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 1
            failureThreshold: 30
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 1
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /data
            - name: tmp
              mountPath: /tmp
      volumes:
        # Recordings and study outputs of this replica. They live as long as the pod;
        # mount a PersistentVolumeClaim here to keep them longer.
        - name: data
          emptyDir:
            sizeLimit: 4Gi
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
