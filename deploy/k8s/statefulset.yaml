# Sharded terraloc servers: every pod loads the whole network map (the
# config's `map`; builtin here) and serves one region of it — pod terraloc-N
# region N — handing vehicles over at region borders.
# Sizing (docs/PERFORMANCE.md "Fourth session", 2-core machine, Cyclone with
# WriteBatch): ~1000 vehicles at 100 Hz per server at ~1 core and 0.3-0.5 GB
# RSS while streaming (175 MB at 500); idle sessions ~12 kB each. Requests
# below fit ~700 streaming vehicles per pod (0.7 headroom), memory to spare.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: terraloc
  labels:
    app.kubernetes.io/name: terraloc
spec:
  serviceName: terraloc
  replicas: 3
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: terraloc
  template:
    metadata:
      labels:
        app.kubernetes.io/name: terraloc
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        fsGroup: 999
        seccompProfile:
          type: RuntimeDefault
      terminationGracePeriodSeconds: 30
      containers:
        - name: server
          image: terraloc:latest
          # Pod terraloc-N owns map region N of REGIONS and backs up region
          # N+1 (a ring): region keys live in etcd under each pod's lease
          # (COORDINATOR, k8s/etcd.yaml); when a pod dies its lease expires
          # and the pod backing up its region takes it; when it returns it
          # gets it handed back (docs/OPERATIONS.md). REGIONS must equal `replicas`.
          command: ["/bin/sh", "-c"]
          args:
            - >-
              i=${POD_NAME##*-};
              exec /usr/bin/terraloc-server
              --config /etc/terraloc-config/terraloc-server.yaml
              --server-id "$POD_NAME" --regions "$REGIONS"
              --own "$i" --backup "$(( (i + 1) % REGIONS ))"
              --coordinator "$COORDINATOR"
          env:
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: REGIONS
              value: "3"
            - name: COORDINATOR
              value: http://terraloc-etcd:2379
            # Unicast DDS discovery between the servers of the headless
            # Service (pod networks rarely carry multicast).
            - name: TERRALOC_DDS_PEER_1
              value: terraloc-0.terraloc
            - name: TERRALOC_DDS_PEER_2
              value: terraloc-1.terraloc
            - name: TERRALOC_DDS_PEER_3
              value: terraloc-2.terraloc
          ports:
            - name: http
              containerPort: 8642
              protocol: TCP
            - name: dds-discovery
              containerPort: 7400
              protocol: UDP
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 10
            periodSeconds: 10
            failureThreshold: 3
          startupProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 2
            failureThreshold: 30
          resources:
            requests:
              cpu: "1"
              memory: 1536Mi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: config
              mountPath: /etc/terraloc-config
              readOnly: true
            - name: state
              mountPath: /var/lib/terraloc
      volumes:
        - name: config
          configMap:
            name: terraloc-config
  volumeClaimTemplates:
    - metadata:
        name: state
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 2Gi
