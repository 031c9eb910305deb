# kubectl apply -k deploy/   — the StatefulSet, its headless Service, the
# region registry (one etcd member, k8s/etcd.yaml), and
# the server configuration as a ConfigMap generated from the very file the
# tests load (deploy/config/terraloc-server.yaml).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - k8s/etcd.yaml
  - k8s/service.yaml
  - k8s/statefulset.yaml
configMapGenerator:
  - name: terraloc-config
    files:
      - config/terraloc-server.yaml
