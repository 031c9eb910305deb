# The region registry of the sharded servers: one etcd member (a StatefulSet
# with its own volume) behind the Service terraloc-etcd:2379. Servers hold
# each region's key under a lease there (docs/OPERATIONS.md, "Ownership").
# One member is a single point of failure for *changes* of ownership only:
# while it is down the servers keep serving until their lease fences
# (lease_ttl_s - margin), then stop answering, and resume when it is back.
# For production run three members (etcd's own StatefulSet recipe); the
# servers need one client URL (the Service), any member answers.
apiVersion: v1
kind: Service
metadata:
  name: terraloc-etcd
  labels:
    app.kubernetes.io/name: terraloc-etcd
spec:
  selector:
    app.kubernetes.io/name: terraloc-etcd
  ports:
    - name: client
      port: 2379
      targetPort: client
      protocol: TCP
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: terraloc-etcd
  labels:
    app.kubernetes.io/name: terraloc-etcd
spec:
  serviceName: terraloc-etcd
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: terraloc-etcd
  template:
    metadata:
      labels:
        app.kubernetes.io/name: terraloc-etcd
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 1000
        fsGroup: 1000
      containers:
        - name: etcd
          image: quay.io/coreos/etcd:v3.4.23
          command:
            - /usr/local/bin/etcd
            - --name=terraloc-etcd-0
            - --data-dir=/var/lib/etcd
            - --listen-client-urls=http://0.0.0.0:2379
            - --advertise-client-urls=http://terraloc-etcd:2379
            - --listen-peer-urls=http://0.0.0.0:2380
            - --initial-advertise-peer-urls=http://terraloc-etcd-0.terraloc-etcd:2380
            - --initial-cluster=terraloc-etcd-0=http://terraloc-etcd-0.terraloc-etcd:2380
          ports:
            - name: client
              containerPort: 2379
              protocol: TCP
            - name: peer
              containerPort: 2380
              protocol: TCP
          readinessProbe:
            httpGet:
              path: /health
              port: client
            periodSeconds: 5
          resources:
            requests:
              cpu: 100m
              memory: 128Mi
            limits:
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
          volumeMounts:
            - name: data
              mountPath: /var/lib/etcd
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 1Gi
