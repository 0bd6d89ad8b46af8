# One Deployment per pbd service (deploy/Containerfile targets). Every pod:
# the unicast DDS configuration from the ConfigMap pbd-dds, the five
# services' headless Services as DDS peers, readiness and liveness probes
# that ask the service itself (pbd-<service> --health-check over DDS; the
# gateway: GET /v1/health). Images: ${PBD_IMAGE_PREFIX}pbd-<service>, here
# "pbd-<service>:latest"; set your registry with kustomize `images:`.
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pbd-perception
  labels: {app.kubernetes.io/name: pbd-perception, app.kubernetes.io/part-of: pbd}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: pbd-perception}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pbd-perception, app.kubernetes.io/part-of: pbd}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
      - name: perception
        image: pbd-perception:latest
        imagePullPolicy: IfNotPresent
        env:
        - {name: PBD_DDS_DOMAIN, valueFrom: {configMapKeyRef: {name: pbd-settings, key: dds_domain}}}
        - {name: CYCLONEDDS_URI, value: "file:///etc/pbd/dds-k8s/cyclonedds.xml"}
        - {name: PBD_DDS_PEER_1, value: pbd-perception-dds}
        - {name: PBD_DDS_PEER_2, value: pbd-learning-dds}
        - {name: PBD_DDS_PEER_3, value: pbd-motion-dds}
        - {name: PBD_DDS_PEER_4, value: pbd-devices-dds}
        - {name: PBD_DDS_PEER_5, value: pbd-gateway-dds}
        - {name: PBD_JOBS_DIR, value: /var/lib/pbd/jobs}
        volumeMounts:
        - {name: dds, mountPath: /etc/pbd/dds-k8s, readOnly: true}
        - {name: jobs, mountPath: /var/lib/pbd/jobs}
        readinessProbe:
          exec: {command: [pbd-perception, --health-check, --health-timeout, "4"]}
          initialDelaySeconds: 5
          periodSeconds: 10
          timeoutSeconds: 6
        livenessProbe:
          exec: {command: [pbd-perception, --health-check, --health-timeout, "4"]}
          initialDelaySeconds: 60
          periodSeconds: 20
          timeoutSeconds: 6
          failureThreshold: 3
        resources:
          requests: {cpu: 100m, memory: 256Mi}
      volumes:
      - {name: dds, configMap: {name: pbd-dds}}
      - {name: jobs, persistentVolumeClaim: {claimName: pbd-jobs}}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pbd-learning
  labels: {app.kubernetes.io/name: pbd-learning, app.kubernetes.io/part-of: pbd}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: pbd-learning}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pbd-learning, app.kubernetes.io/part-of: pbd}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
      - name: learning
        image: pbd-learning:latest
        imagePullPolicy: IfNotPresent
        env:
        - {name: PBD_DDS_DOMAIN, valueFrom: {configMapKeyRef: {name: pbd-settings, key: dds_domain}}}
        - {name: CYCLONEDDS_URI, value: "file:///etc/pbd/dds-k8s/cyclonedds.xml"}
        - {name: PBD_DDS_PEER_1, value: pbd-perception-dds}
        - {name: PBD_DDS_PEER_2, value: pbd-learning-dds}
        - {name: PBD_DDS_PEER_3, value: pbd-motion-dds}
        - {name: PBD_DDS_PEER_4, value: pbd-devices-dds}
        - {name: PBD_DDS_PEER_5, value: pbd-gateway-dds}
        - {name: PBD_JOBS_DIR, value: /var/lib/pbd/jobs}
        - {name: PBD_STORE_PASSWORD, valueFrom: {secretKeyRef: {name: pbd-store, key: password}}}
        - {name: PBD_STORE_URL, value: "postgresql:host=pbd-store port=5432 dbname=pbd user=pbd password=$(PBD_STORE_PASSWORD) connect_timeout=5"}
        volumeMounts:
        - {name: dds, mountPath: /etc/pbd/dds-k8s, readOnly: true}
        - {name: jobs, mountPath: /var/lib/pbd/jobs}
        readinessProbe:
          exec: {command: [pbd-learning, --health-check, --health-timeout, "4"]}
          initialDelaySeconds: 5
          periodSeconds: 10
          timeoutSeconds: 6
        livenessProbe:
          exec: {command: [pbd-learning, --health-check, --health-timeout, "4"]}
          initialDelaySeconds: 60
          periodSeconds: 20
          timeoutSeconds: 6
          failureThreshold: 3
        resources:
          requests: {cpu: 100m, memory: 256Mi}
      volumes:
      - {name: dds, configMap: {name: pbd-dds}}
      - {name: jobs, persistentVolumeClaim: {claimName: pbd-jobs}}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pbd-motion
  labels: {app.kubernetes.io/name: pbd-motion, app.kubernetes.io/part-of: pbd}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: pbd-motion}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pbd-motion, app.kubernetes.io/part-of: pbd}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
      - name: motion
        image: pbd-motion:latest
        imagePullPolicy: IfNotPresent
        env:
        - {name: PBD_DDS_DOMAIN, valueFrom: {configMapKeyRef: {name: pbd-settings, key: dds_domain}}}
        - {name: CYCLONEDDS_URI, value: "file:///etc/pbd/dds-k8s/cyclonedds.xml"}
        - {name: PBD_DDS_PEER_1, value: pbd-perception-dds}
        - {name: PBD_DDS_PEER_2, value: pbd-learning-dds}
        - {name: PBD_DDS_PEER_3, value: pbd-motion-dds}
        - {name: PBD_DDS_PEER_4, value: pbd-devices-dds}
        - {name: PBD_DDS_PEER_5, value: pbd-gateway-dds}
        - {name: PBD_JOBS_DIR, value: /var/lib/pbd/jobs}
        - {name: PBD_STORE_PASSWORD, valueFrom: {secretKeyRef: {name: pbd-store, key: password}}}
        - {name: PBD_STORE_URL, value: "postgresql:host=pbd-store port=5432 dbname=pbd user=pbd password=$(PBD_STORE_PASSWORD) connect_timeout=5"}
        volumeMounts:
        - {name: dds, mountPath: /etc/pbd/dds-k8s, readOnly: true}
        readinessProbe:
          exec: {command: [pbd-motion, --health-check, --health-timeout, "4"]}
          initialDelaySeconds: 5
          periodSeconds: 10
          timeoutSeconds: 6
        livenessProbe:
          exec: {command: [pbd-motion, --health-check, --health-timeout, "4"]}
          initialDelaySeconds: 60
          periodSeconds: 20
          timeoutSeconds: 6
          failureThreshold: 3
        resources:
          requests: {cpu: 100m, memory: 256Mi}
      volumes:
      - {name: dds, configMap: {name: pbd-dds}}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pbd-devices
  labels: {app.kubernetes.io/name: pbd-devices, app.kubernetes.io/part-of: pbd}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: pbd-devices}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pbd-devices, app.kubernetes.io/part-of: pbd}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
      - name: devices
        image: pbd-devices:latest
        imagePullPolicy: IfNotPresent
        env:
        - {name: PBD_DDS_DOMAIN, valueFrom: {configMapKeyRef: {name: pbd-settings, key: dds_domain}}}
        - {name: CYCLONEDDS_URI, value: "file:///etc/pbd/dds-k8s/cyclonedds.xml"}
        - {name: PBD_DDS_PEER_1, value: pbd-perception-dds}
        - {name: PBD_DDS_PEER_2, value: pbd-learning-dds}
        - {name: PBD_DDS_PEER_3, value: pbd-motion-dds}
        - {name: PBD_DDS_PEER_4, value: pbd-devices-dds}
        - {name: PBD_DDS_PEER_5, value: pbd-gateway-dds}
        - {name: PBD_JOBS_DIR, value: /var/lib/pbd/jobs}
        volumeMounts:
        - {name: dds, mountPath: /etc/pbd/dds-k8s, readOnly: true}
        - {name: jobs, mountPath: /var/lib/pbd/jobs, readOnly: true}
        readinessProbe:
          exec: {command: [pbd-devices, --health-check, --health-timeout, "4"]}
          initialDelaySeconds: 5
          periodSeconds: 10
          timeoutSeconds: 6
        livenessProbe:
          exec: {command: [pbd-devices, --health-check, --health-timeout, "4"]}
          initialDelaySeconds: 60
          periodSeconds: 20
          timeoutSeconds: 6
          failureThreshold: 3
        resources:
          requests: {cpu: 100m, memory: 256Mi}
      volumes:
      - {name: dds, configMap: {name: pbd-dds}}
      - {name: jobs, persistentVolumeClaim: {claimName: pbd-jobs}}
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pbd-gateway
  labels: {app.kubernetes.io/name: pbd-gateway, app.kubernetes.io/part-of: pbd}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: pbd-gateway}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pbd-gateway, app.kubernetes.io/part-of: pbd}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 10001, runAsGroup: 10001, fsGroup: 10001}
      containers:
      - name: gateway
        image: pbd-gateway:latest
        imagePullPolicy: IfNotPresent
        ports:
        - {name: http, containerPort: 8080}
        env:
        - {name: PBD_DDS_DOMAIN, valueFrom: {configMapKeyRef: {name: pbd-settings, key: dds_domain}}}
        - {name: CYCLONEDDS_URI, value: "file:///etc/pbd/dds-k8s/cyclonedds.xml"}
        - {name: PBD_DDS_PEER_1, value: pbd-perception-dds}
        - {name: PBD_DDS_PEER_2, value: pbd-learning-dds}
        - {name: PBD_DDS_PEER_3, value: pbd-motion-dds}
        - {name: PBD_DDS_PEER_4, value: pbd-devices-dds}
        - {name: PBD_DDS_PEER_5, value: pbd-gateway-dds}
        - {name: PBD_JOBS_DIR, value: /var/lib/pbd/jobs}
        - {name: PBD_STORE_PASSWORD, valueFrom: {secretKeyRef: {name: pbd-store, key: password}}}
        - {name: PBD_STORE_URL, value: "postgresql:host=pbd-store port=5432 dbname=pbd user=pbd password=$(PBD_STORE_PASSWORD) connect_timeout=5"}
        - {name: PBD_GATEWAY_LISTEN_ADDRESS, value: 0.0.0.0}
        - {name: PBD_GATEWAY_LISTEN_PORT, value: "8080"}
        - {name: PBD_GATEWAY_TOKEN_FILE, value: /etc/pbd/tokens/tokens}
        volumeMounts:
        - {name: dds, mountPath: /etc/pbd/dds-k8s, readOnly: true}
        - {name: jobs, mountPath: /var/lib/pbd/jobs}
        - {name: tokens, mountPath: /etc/pbd/tokens, readOnly: true}
        readinessProbe:
          httpGet: {path: /v1/health, port: http}
          initialDelaySeconds: 5
          periodSeconds: 10
          timeoutSeconds: 6
        livenessProbe:
          httpGet: {path: /v1/health, port: http}
          initialDelaySeconds: 60
          periodSeconds: 20
          timeoutSeconds: 6
          failureThreshold: 3
        resources:
          requests: {cpu: 100m, memory: 256Mi}
      volumes:
      - {name: dds, configMap: {name: pbd-dds}}
      - {name: jobs, persistentVolumeClaim: {claimName: pbd-jobs}}
      - {name: tokens, secret: {secretName: pbd-gateway-tokens}}
