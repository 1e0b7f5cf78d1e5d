apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: pushlab-models
  namespace: pushlab
spec:
  accessModes: [ReadWriteOnce]
  resources: {requests: {storage: 1Gi}}
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: pushlab-recordings
  namespace: pushlab
spec:
  accessModes: [ReadWriteOnce]
  resources: {requests: {storage: 20Gi}}
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: pushlab-datasets
  namespace: pushlab
spec:
  accessModes: [ReadWriteOnce]
  resources: {requests: {storage: 5Gi}}
