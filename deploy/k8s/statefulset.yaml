# Sharded terraloc servers: one pod per region map. Pod terraloc-N loads the
# map /var/lib/terraloc/maps/terraloc-N.db (provisioned into its volume by
# the operator: terraloc map synth|import-survey; the image's builtin map is
# the fallback for a first try) and reports server id terraloc-N.
# Sizing (docs/PERFORMANCE.md, 2-core machine, Cyclone): ~600 vehicles at
# 100 Hz per server at ~0.9 core and ~1 GB RSS while streaming; idle
# sessions ~15 kB each. Requests below fit ~500 streaming vehicles per pod.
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
          args:
            - --config
            - /etc/terraloc-config/terraloc-server.yaml
            - --server-id
            - $(POD_NAME)
          env:
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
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
              memory: 1Gi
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
