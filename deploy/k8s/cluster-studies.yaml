# Studies placed on the cluster (POST /api/v1/studies with "placement": "cluster"):
# the server creates each study's Indexed Job itself, through the Kubernetes API, as
# this ServiceAccount, whose Role allows Jobs in this namespace only: create one,
# read its status, delete it when the study is cancelled. Nothing else: no pods, no
# secrets, no other namespace. The Jobs' pods mount the shared ReadWriteMany claim
# telar-studies (deploy/k8s/study-job.yaml makes it), as the server does at
# /studies; docs/deploy.md has the patch that gives the StatefulSet this account,
# the claim and TELAR_CLUSTER_IMAGE.
apiVersion: v1
kind: ServiceAccount
metadata:
  name: telar
  labels:
    app.kubernetes.io/name: telar
# The token is mounted only into pods that ask for it (the patched StatefulSet).
automountServiceAccountToken: false
---
apiVersion: rbac.authorization.k8s.io/v1
kind: Role
metadata:
  name: telar-study-jobs
  labels:
    app.kubernetes.io/name: telar
rules:
  - apiGroups: ["batch"]
    resources: ["jobs"]
    verbs: ["create", "get", "delete"]
---
apiVersion: rbac.authorization.k8s.io/v1
kind: RoleBinding
metadata:
  name: telar-study-jobs
  labels:
    app.kubernetes.io/name: telar
subjects:
  - kind: ServiceAccount
    name: telar
roleRef:
  apiGroup: rbac.authorization.k8s.io
  kind: Role
  name: telar-study-jobs
