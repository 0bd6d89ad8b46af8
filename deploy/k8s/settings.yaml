# Settings every pbd pod reads. dds_domain: the DDS domain of this
# deployment (two deployments in one namespace or network need two domains).
apiVersion: v1
kind: ConfigMap
metadata:
  name: pbd-settings
  labels: {app.kubernetes.io/part-of: pbd}
data:
  dds_domain: "0"
