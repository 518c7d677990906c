# A study spread over the cluster: the runs of one sweep in 4 slices, one pod each,
# as a Kubernetes Indexed Job over a shared ReadWriteMany volume; then the aggregate
# as a Job of its own, applied once the slices' Job is complete (docs/deploy.md):
#
#   kubectl apply -f deploy/k8s/study-job.yaml             # the volume and the slices
#   kubectl wait --for=condition=complete --timeout=24h job/telar-study-slices
#   kubectl create job telar-study-aggregate --from=cronjob/telar-study-aggregate
#
# Each pod plans the study into the volume first (an init container: every pod
# writes the same plan, whole, so whichever comes first is the one the others find),
# then runs its slice, JOB_COMPLETION_INDEX (0 to 3), skipping the runs already
# finished: a pod that fails is retried for its own index alone
# (backoffLimitPerIndex), and a retry does only the runs its first try left. The
# study here is the report's forces-over-time; put a study spec file on the volume
# and name it instead (telar study plan /studies/sweep.json ...) for a sweep of
# your own.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: telar-studies
  labels:
    app.kubernetes.io/name: telar-study
spec:
  # Every slice's pod mounts it at once, on whichever nodes they land.
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 10Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: telar-study-slices
  labels:
    app.kubernetes.io/name: telar-study
spec:
  completionMode: Indexed
  # The slices; keep it equal to --slices below.
  completions: 4
  parallelism: 4
  # A failed slice is retried alone, twice; the others carry on.
  backoffLimitPerIndex: 2
  podFailurePolicy:
    rules:
      # Exit 2: the study or its plan is wrong; retrying cannot help.
      - action: FailIndex
        onExitCodes:
          containerName: slice
          operator: In
          values: [2]
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels:
        app.kubernetes.io/name: telar-study
    spec:
      restartPolicy: Never
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      initContainers:
        - name: plan
          image: telar:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["study", "plan", "forces-over-time", "--slices", "4", "--out", "/studies/forces-over-time"]
          volumeMounts:
            - name: studies
              mountPath: /studies
          resources:
            requests:
              cpu: 100m
              memory: 64Mi
            limits:
              cpu: "1"
              memory: 256Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
      containers:
        - name: slice
          image: telar:0.1.0
          imagePullPolicy: IfNotPresent
          # The slice is JOB_COMPLETION_INDEX, which the Job sets in each pod.
          args: ["study", "run-slice", "/studies/forces-over-time", "--threads", "2", "--quiet"]
          volumeMounts:
            - name: studies
              mountPath: /studies
          resources:
            requests:
              cpu: "2"
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
      volumes:
        - name: studies
          persistentVolumeClaim:
            claimName: telar-studies
---
# The aggregate, as a template to make a Job from once the slices are done
# (kubectl create job --from=cronjob/...); suspended, it never runs on a schedule.
apiVersion: batch/v1
kind: CronJob
metadata:
  name: telar-study-aggregate
  labels:
    app.kubernetes.io/name: telar-study
spec:
  schedule: "0 0 1 1 *"
  suspend: true
  jobTemplate:
    spec:
      backoffLimit: 2
      ttlSecondsAfterFinished: 86400
      template:
        metadata:
          labels:
            app.kubernetes.io/name: telar-study
        spec:
          restartPolicy: Never
          automountServiceAccountToken: false
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            fsGroup: 10001
            seccompProfile:
              type: RuntimeDefault
          containers:
            - name: aggregate
              image: telar:0.1.0
              imagePullPolicy: IfNotPresent
              # Writes the CSVs, plots, report.md and summary.json into the folder.
              args: ["study", "aggregate", "/studies/forces-over-time"]
              volumeMounts:
                - name: studies
                  mountPath: /studies
              resources:
                requests:
                  cpu: 500m
                  memory: 128Mi
                limits:
                  cpu: "1"
                  memory: 512Mi
              securityContext:
                allowPrivilegeEscalation: false
                readOnlyRootFilesystem: true
                capabilities:
                  drop: ["ALL"]
          volumes:
            - name: studies
              persistentVolumeClaim:
                claimName: telar-studies
