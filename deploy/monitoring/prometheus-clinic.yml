# Prometheus beside the clinic layout (deploy/docker/compose.yaml, profile "monitoring").
global:
  scrape_interval: 15s
  evaluation_interval: 15s
rule_files:
  - /etc/prometheus/alerts.yml
scrape_configs:
  - job_name: emotion-server
    static_configs:
      - targets: ["server:9464"]
  - job_name: emotion-web
    static_configs:
      - targets: ["web:9465"]
