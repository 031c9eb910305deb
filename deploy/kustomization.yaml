# kubectl apply -k deploy/   — the StatefulSet, its headless Service, and
# the server configuration as a ConfigMap generated from the very file the
# tests load (deploy/config/terraloc-server.yaml).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - k8s/service.yaml
  - k8s/statefulset.yaml
configMapGenerator:
  - name: terraloc-config
    files:
      - config/terraloc-server.yaml
