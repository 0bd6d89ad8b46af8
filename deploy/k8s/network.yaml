# The gateway's Service (the HTTP API: the only network entry point), and one
# headless Service per pbd service: a stable DNS name resolving to the pod's
# address, the unicast DDS peers of every pod (PBD_DDS_PEER_1..5). Not-ready
# pods are published: DDS discovery is what makes them ready.
apiVersion: v1
kind: Service
metadata:
  name: pbd-gateway
  labels: {app.kubernetes.io/name: pbd-gateway, app.kubernetes.io/part-of: pbd}
spec:
  selector: {app.kubernetes.io/name: pbd-gateway}
  ports:
  - {name: http, port: 8080, targetPort: http}
---
apiVersion: v1
kind: Service
metadata:
  name: pbd-perception-dds
  labels: {app.kubernetes.io/name: pbd-perception, app.kubernetes.io/part-of: pbd}
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector: {app.kubernetes.io/name: pbd-perception}
  ports:
  - {name: dds-discovery, port: 7400, protocol: UDP}
---
apiVersion: v1
kind: Service
metadata:
  name: pbd-learning-dds
  labels: {app.kubernetes.io/name: pbd-learning, app.kubernetes.io/part-of: pbd}
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector: {app.kubernetes.io/name: pbd-learning}
  ports:
  - {name: dds-discovery, port: 7400, protocol: UDP}
---
apiVersion: v1
kind: Service
metadata:
  name: pbd-motion-dds
  labels: {app.kubernetes.io/name: pbd-motion, app.kubernetes.io/part-of: pbd}
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector: {app.kubernetes.io/name: pbd-motion}
  ports:
  - {name: dds-discovery, port: 7400, protocol: UDP}
---
apiVersion: v1
kind: Service
metadata:
  name: pbd-devices-dds
  labels: {app.kubernetes.io/name: pbd-devices, app.kubernetes.io/part-of: pbd}
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector: {app.kubernetes.io/name: pbd-devices}
  ports:
  - {name: dds-discovery, port: 7400, protocol: UDP}
---
apiVersion: v1
kind: Service
metadata:
  name: pbd-gateway-dds
  labels: {app.kubernetes.io/name: pbd-gateway, app.kubernetes.io/part-of: pbd}
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector: {app.kubernetes.io/name: pbd-gateway}
  ports:
  - {name: dds-discovery, port: 7400, protocol: UDP}
