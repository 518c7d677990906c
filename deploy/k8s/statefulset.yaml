# telar: the cloth simulation server, as replicas behind one Service.
# A StatefulSet: each replica has a stable name (telar-0, telar-1, ...), put into every
# id it hands out, and a PersistentVolumeClaim of its own for its runs' files and its
# embedded catalogue, so that a rescheduled pod comes back with the same name and the
# same runs, and an id keeps naming the replica that holds its files. Each replica
# advertises its pod address, so requests reach the replica that holds a session
# (docs/deploy.md). For one catalogue of every replica's runs, set TELAR_DATABASE_URL
# (PostgreSQL) from a Secret; see docs/deploy.md.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: telar
  labels:
    app.kubernetes.io/name: telar
spec:
  serviceName: telar-peers
  replicas: 2
  # Replicas start and stop independently; none waits for another.
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: telar
  updateStrategy:
    type: RollingUpdate
  persistentVolumeClaimRetentionPolicy:
    whenDeleted: Retain
    whenScaled: Retain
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
            # API tokens are required; the admin token comes from a Secret:
            #   kubectl create secret generic telar-admin-token \
            #     --from-literal=token=telar_admin_$(openssl rand -hex 32)
            - name: TELAR_AUTH
              value: tokens
            - name: TELAR_ADMIN_TOKEN
              valueFrom:
                secretKeyRef:
                  name: telar-admin-token
                  key: token
            # A catalogue shared by every replica (optional): uncomment, with a Secret
            # holding postgres://USER:PASSWORD@HOST:5432/telar under the key url.
            # - name: TELAR_DATABASE_URL
            #   valueFrom:
            #     secretKeyRef:
            #       name: telar-database
            #       key: url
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
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
  # /data of each replica: its runs' files and, without TELAR_DATABASE_URL, its
  # catalogue (telar.db). Kept when the pod is rescheduled, scaled down or deleted.
  volumeClaimTemplates:
    - apiVersion: v1
      kind: PersistentVolumeClaim
      metadata:
        name: data
        labels:
          app.kubernetes.io/name: telar
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 10Gi
