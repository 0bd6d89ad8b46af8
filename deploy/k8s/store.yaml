# PostgreSQL as pbd's model store: a StatefulSet with its own volume claim,
# and the Service pbd-store the services' PBD_STORE_URL names. The password
# is the Secret pbd-store (key password): create it before applying, e.g.
#   kubectl create secret generic pbd-store --from-literal=password="$(openssl rand -hex 16)"
apiVersion: v1
kind: Service
metadata:
  name: pbd-store
  labels: {app.kubernetes.io/name: pbd-store, app.kubernetes.io/part-of: pbd}
spec:
  selector: {app.kubernetes.io/name: pbd-store}
  ports:
  - {name: postgresql, port: 5432, targetPort: postgresql}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: pbd-store
  labels: {app.kubernetes.io/name: pbd-store, app.kubernetes.io/part-of: pbd}
spec:
  serviceName: pbd-store
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: pbd-store}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pbd-store, app.kubernetes.io/part-of: pbd}
    spec:
      # uid/gid of Debian's postgres user in the image (deploy/store.Containerfile)
      securityContext: {runAsNonRoot: true, runAsUser: 100, runAsGroup: 102, fsGroup: 102}
      containers:
      - name: store
        image: pbd-store:latest
        imagePullPolicy: IfNotPresent
        ports:
        - {name: postgresql, containerPort: 5432}
        env:
        - {name: POSTGRES_PASSWORD, valueFrom: {secretKeyRef: {name: pbd-store, key: password}}}
        # initdb wants an empty directory: the volume's root may hold lost+found.
        - {name: PGDATA, value: /var/lib/postgresql/data/pgdata}
        volumeMounts:
        - {name: data, mountPath: /var/lib/postgresql/data}
        readinessProbe:
          exec: {command: [pg_isready, -q, -h, 127.0.0.1, -U, pbd, -d, pbd]}
          initialDelaySeconds: 5
          periodSeconds: 10
        livenessProbe:
          exec: {command: [pg_isready, -q, -h, 127.0.0.1]}
          initialDelaySeconds: 30
          periodSeconds: 20
          failureThreshold: 3
  volumeClaimTemplates:
  - metadata: {name: data}
    spec:
      accessModes: [ReadWriteOnce]
      resources: {requests: {storage: 5Gi}}
---
# jobs.dir: uploaded bundles, reports and pictures, written by the gateway,
# learning and perception, read by devices. Pods on several nodes need a
# ReadWriteMany storage class (NFS, CephFS...); on one node ReadWriteOnce works.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: pbd-jobs
  labels: {app.kubernetes.io/part-of: pbd}
spec:
  accessModes: [ReadWriteMany]
  resources: {requests: {storage: 20Gi}}
