# The Zenoh router. Its config is deploy/zenoh/router.json5 as a ConfigMap, its certificates the
# `zenoh-tls` secret (see docs/deploy.md); each pod mounts the CA and its own identity only:
#   kubectl -n pushlab create configmap zenoh-router --from-file=router.json5=deploy/zenoh/router.json5
#   kubectl -n pushlab create secret generic zenoh-tls --from-file=deploy/zenoh/tls/
# It listens on its pod address, TLS only (the file's compose hostname is replaced by --listen).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: zenoh-router
  namespace: pushlab
  labels: {app.kubernetes.io/name: zenoh-router, app.kubernetes.io/part-of: pushlab}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: zenoh-router}
  template:
    metadata:
      labels: {app.kubernetes.io/name: zenoh-router, app.kubernetes.io/part-of: pushlab}
    spec:
      containers:
        - name: zenohd
          image: eclipse/zenoh:1.10.2
          args: ["-c", "/etc/zenoh/router.json5", "--listen", "tls/$(POD_IP):7447"]
          env:
            - name: POD_IP
              valueFrom: {fieldRef: {fieldPath: status.podIP}}
          ports:
            - {name: zenoh-tls, containerPort: 7447}
          readinessProbe:
            tcpSocket: {port: zenoh-tls}
            periodSeconds: 5
          livenessProbe:
            exec:
              command: ["wget", "-q", "-O", "-", "http://127.0.0.1:8000/@/*/router"]
            periodSeconds: 15
          resources:
            requests: {cpu: 200m, memory: 64Mi}
          volumeMounts:
            - {name: config, mountPath: /etc/zenoh/router.json5, subPath: router.json5, readOnly: true}
            - {name: tls, mountPath: /etc/zenoh/tls, readOnly: true}
      volumes:
        - name: config
          configMap: {name: zenoh-router}
        - name: tls
          secret:
            secretName: zenoh-tls
            items:
              - {key: ca.pem, path: ca.pem}
              - {key: router.pem, path: router.pem}
              - {key: router-key.pem, path: router-key.pem, mode: 0400}
---
apiVersion: v1
kind: Service
metadata:
  name: zenoh-router
  namespace: pushlab
spec:
  selector: {app.kubernetes.io/name: zenoh-router}
  ports:
    - {name: zenoh-tls, port: 7447, targetPort: zenoh-tls}
