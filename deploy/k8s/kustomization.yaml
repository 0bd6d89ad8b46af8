# kubectl apply -k deploy/k8s   (after creating the Secrets pbd-store and
# pbd-gateway-tokens: deploy/README.md). Validated without a cluster by
# deploy/k8s/check-manifests.py.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
- settings.yaml
- dds-configmap.yaml
- store.yaml
- network.yaml
- services.yaml
