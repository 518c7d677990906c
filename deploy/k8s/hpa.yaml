# More replicas under CPU load. Scaling down drains a replica and ends its sessions
# (its volume and runs are kept, and come back with the replica), so it is slow and
# one pod at a time.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: telar
  labels:
    app.kubernetes.io/name: telar
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: StatefulSet
    name: telar
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 30
      policies:
        - type: Pods
          value: 2
          periodSeconds: 60
    scaleDown:
      stabilizationWindowSeconds: 900
      policies:
        - type: Pods
          value: 1
          periodSeconds: 600
