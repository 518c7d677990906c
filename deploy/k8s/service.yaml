# The entry point: any replica. A client that creates a session then talks to the
# session's own replica (its stream_url); a request that lands on another replica is
# redirected there (307). ClientIP affinity keeps a browser viewer on one replica.
apiVersion: v1
kind: Service
metadata:
  name: telar
  labels:
    app.kubernetes.io/name: telar
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: telar
  sessionAffinity: ClientIP
  sessionAffinityConfig:
    clientIP:
      timeoutSeconds: 10800
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
---
# Headless: its DNS name resolves to every ready replica, which is how replicas find
# each other (TELAR_PEERS=dns:telar-peers:8080). A draining replica is not ready and
# drops out, so its sessions are then reported as gone, not redirected to it.
apiVersion: v1
kind: Service
metadata:
  name: telar-peers
  labels:
    app.kubernetes.io/name: telar
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: telar
  ports:
    - name: http
      port: 8080
      targetPort: http
      protocol: TCP
