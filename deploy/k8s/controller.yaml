apiVersion: apps/v1
kind: Deployment
metadata:
  name: pushlab-controller
  namespace: pushlab
  labels: {app.kubernetes.io/name: pushlab-controller, app.kubernetes.io/part-of: pushlab}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: pushlab-controller}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pushlab-controller, app.kubernetes.io/part-of: pushlab}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001}
      containers:
        - name: controller
          image: pushlab:0.1
          args: ["serve", "controller", "--all"]
          env:
            - {name: ZENOH_CONFIG, value: /etc/pushlab/zenoh.json5}
          livenessProbe:
            exec:
              command: ["python", "-m", "pushlab.health", "live", "--role", "controller"]
            initialDelaySeconds: 20
            periodSeconds: 20
            timeoutSeconds: 10
          resources:
            requests: {cpu: "1", memory: 256Mi}
          volumeMounts:
            - {name: zenoh-config, mountPath: /etc/pushlab, readOnly: true}
            - {name: tls, mountPath: /etc/zenoh/tls, readOnly: true}
      volumes:
        - name: zenoh-config
          configMap: {name: pushlab-zenoh}
        - name: tls
          secret:
            secretName: zenoh-tls
            items:
              - {key: ca.pem, path: ca.pem}
              - {key: controller.pem, path: identity.pem}
              - {key: controller-key.pem, path: identity-key.pem, mode: 0400}
