# Headless Service: stable DNS names terraloc-N.terraloc for DDS unicast
# peers and for Prometheus to scrape each server separately.
apiVersion: v1
kind: Service
metadata:
  name: terraloc
  labels:
    app.kubernetes.io/name: terraloc
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector:
    app.kubernetes.io/name: terraloc
  ports:
    - name: http
      port: 8642
      targetPort: http
      protocol: TCP
    - name: dds-discovery
      port: 7400
      targetPort: dds-discovery
      protocol: UDP
