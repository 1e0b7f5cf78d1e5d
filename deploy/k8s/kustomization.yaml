# kubectl apply -k deploy/k8s   (after creating the zenoh-router ConfigMap and zenoh-tls secret)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: pushlab
resources:
  - namespace.yaml
  - volumes.yaml
  - pushlab-config.yaml
  - zenoh-router.yaml
  - sim.yaml
  - controller.yaml
  - classifier.yaml
  - recorder.yaml
