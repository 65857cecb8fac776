# Prometheus beside the group layout (deploy/group/compose.yaml, profile "monitoring"): the three
# replicas on the back network, each with its own metrics listener.
global:
  scrape_interval: 15s
  evaluation_interval: 15s
rule_files:
  - /etc/prometheus/alerts.yml
scrape_configs:
  - job_name: emotion-server
    static_configs:
      - targets: ["replica1:9464", "replica2:9464", "replica3:9464"]
