# The session server, the web portal (http://localhost:8080/) and a demo agent with the simulated
# player:
#   docker compose -f deploy/docker/compose.yaml up --build
# Then create accounts with emotionctl (docs/operations.md, "Containers"). With Prometheus and
# Grafana (http://localhost:3000/, the E-Motion dashboard; docs/operations.md, "Metrics"):
#   docker compose -f deploy/docker/compose.yaml --profile monitoring up --build
services:
  server:
    build:
      context: ../..
      dockerfile: deploy/docker/Dockerfile
    image: emotion-server
    # Metrics on the compose network only: the port is not published.
    command: ["--listen", "0.0.0.0:50051", "--allow-remote", "--metrics-listen", "0.0.0.0:9464"]
    ports:
      - "50051:50051"
    volumes:
      - emotion-data:/var/lib/emotion
    healthcheck:
      # gRPC health service; emotionctl's `health` probes it.
      test: ["CMD", "emotionctl", "--server", "127.0.0.1:50051", "health"]
      interval: 10s
      timeout: 3s
      retries: 5
  web:
    image: emotion-server
    depends_on:
      server:
        condition: service_healthy
    entrypoint: ["emotion-web"]
    # Inside the container the published port is the boundary; give --tls-cert/--tls-key (and
    # --ca for the server) for anything beyond a trial.
    command: ["--server", "server:50051", "--listen", "0.0.0.0:8080", "--allow-remote",
              "--metrics-listen", "0.0.0.0:9465"]
    ports:
      - "8080:8080"
  demo-agent:
    image: emotion-server
    depends_on:
      server:
        condition: service_healthy
    entrypoint: ["emotion-agent"]
    command: ["--server", "server:50051", "--source", "sim", "--token-file", "/run/secrets/player_token"]
    secrets:
      - player_token
  prometheus:
    image: prom/prometheus:v2.45.0
    profiles: ["monitoring"]
    command: ["--config.file=/etc/prometheus/prometheus.yml"]
    volumes:
      - ../monitoring/prometheus-clinic.yml:/etc/prometheus/prometheus.yml:ro
      - ../monitoring/alerts.yml:/etc/prometheus/alerts.yml:ro
    ports:
      - "127.0.0.1:9090:9090"
  grafana:
    image: grafana/grafana:10.0.3
    profiles: ["monitoring"]
    depends_on: [prometheus]
    volumes:
      - ../monitoring/grafana/provisioning:/etc/grafana/provisioning:ro
      - ../monitoring/grafana/dashboards:/var/lib/grafana/dashboards:ro
    ports:
      - "127.0.0.1:3000:3000"
volumes:
  emotion-data:
secrets:
  player_token:
    file: ./player.token   # `emotionctl login` as the demo player, then copy its token file here
