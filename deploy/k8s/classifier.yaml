apiVersion: apps/v1
kind: Deployment
metadata:
  name: pushlab-classifier
  namespace: pushlab
  labels: {app.kubernetes.io/name: pushlab-classifier, app.kubernetes.io/part-of: pushlab}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: pushlab-classifier}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pushlab-classifier, app.kubernetes.io/part-of: pushlab}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, fsGroup: 10001}
      containers:
        - name: classifier
          image: pushlab:0.1
          # binds the pod's own address (downward API), reached through the Service below
          args: ["serve", "classifier", "--host", "$(POD_IP)", "--port", "8000", "--models", "/data/models"]
          env:
            - name: POD_IP
              valueFrom: {fieldRef: {fieldPath: status.podIP}}
            - {name: ZENOH_CONFIG, value: /etc/pushlab/zenoh.json5}
          ports:
            - {name: http, containerPort: 8000}
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 10
          livenessProbe:
            httpGet: {path: /livez, port: http}
            initialDelaySeconds: 15
            periodSeconds: 20
          resources:
            requests: {cpu: 500m, memory: 512Mi}
          volumeMounts:
            - {name: models, mountPath: /data/models}
            - {name: zenoh-config, mountPath: /etc/pushlab, readOnly: true}
            - {name: tls, mountPath: /etc/zenoh/tls, readOnly: true}
      volumes:
        - name: models
          persistentVolumeClaim: {claimName: pushlab-models}
        - name: zenoh-config
          configMap: {name: pushlab-zenoh}
        - name: tls
          secret:
            secretName: zenoh-tls
            items:
              - {key: ca.pem, path: ca.pem}
              - {key: classifier.pem, path: identity.pem}
              - {key: classifier-key.pem, path: identity-key.pem, mode: 0400}
---
apiVersion: v1
kind: Service
metadata:
  name: pushlab-classifier
  namespace: pushlab
spec:
  selector: {app.kubernetes.io/name: pushlab-classifier}
  ports:
    - {name: http, port: 8000, targetPort: http}
