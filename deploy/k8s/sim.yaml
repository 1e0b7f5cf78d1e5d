# Sim workers: a scalable Deployment (`kubectl -n pushlab scale deployment/pushlab-sim --replicas=8`).
# Each pod is one robot, named after the pod (pod names are valid robot ids); the controller
# serves every robot it sees, so scaling needs nothing else.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pushlab-sim
  namespace: pushlab
  labels: {app.kubernetes.io/name: pushlab-sim, app.kubernetes.io/part-of: pushlab}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: pushlab-sim}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pushlab-sim, app.kubernetes.io/part-of: pushlab}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001}
      containers:
        - name: sim
          image: pushlab:0.1
          args: ["serve", "sim", "--robot", "$(POD_NAME)", "--bodies-hz", "50"]
          env:
            - name: POD_NAME
              valueFrom: {fieldRef: {fieldPath: metadata.name}}
            - {name: ZENOH_CONFIG, value: /etc/pushlab/zenoh.json5}
          livenessProbe:
            exec:
              # probes are not expanded like args: the shell reads the variable
              command: ["sh", "-c", "exec python -m pushlab.health live --role sim --robot \"$POD_NAME\""]
            initialDelaySeconds: 20
            periodSeconds: 20
            timeoutSeconds: 10
          resources:
            requests: {cpu: "1", memory: 256Mi}
            limits: {memory: 1Gi}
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
              - {key: sim.pem, path: identity.pem}
              - {key: sim-key.pem, path: identity-key.pem, mode: 0400}
