# One recorder (it writes one .rrd per episode of every robot it hears); Recreate so two never
# write the same volume.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pushlab-recorder
  namespace: pushlab
  labels: {app.kubernetes.io/name: pushlab-recorder, app.kubernetes.io/part-of: pushlab}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app.kubernetes.io/name: pushlab-recorder}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pushlab-recorder, app.kubernetes.io/part-of: pushlab}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, fsGroup: 10001}
      terminationGracePeriodSeconds: 30  # SIGTERM: drain, close every recording
      containers:
        - name: recorder
          image: pushlab:0.1
          args: ["serve", "recorder", "--out", "/data/recordings"]
          env:
            - {name: ZENOH_CONFIG, value: /etc/pushlab/zenoh.json5}
          livenessProbe:
            exec:
              command: ["python", "-m", "pushlab.health", "live", "--role", "recorder"]
            initialDelaySeconds: 20
            periodSeconds: 20
            timeoutSeconds: 10
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {cpu: "1", memory: 2Gi}
          volumeMounts:
            - {name: recordings, mountPath: /data/recordings}
            - {name: zenoh-config, mountPath: /etc/pushlab, readOnly: true}
            - {name: tls, mountPath: /etc/zenoh/tls, readOnly: true}
      volumes:
        - name: recordings
          persistentVolumeClaim: {claimName: pushlab-recordings}
        - name: zenoh-config
          configMap: {name: pushlab-zenoh}
        - name: tls
          secret:
            secretName: zenoh-tls
            items:
              - {key: ca.pem, path: ca.pem}
              - {key: recorder.pem, path: identity.pem}
              - {key: recorder-key.pem, path: identity-key.pem, mode: 0400}
