apiVersion: 1
providers:
  - name: emotion
    folder: E-Motion
    type: file
    options:
      path: /var/lib/grafana/dashboards
