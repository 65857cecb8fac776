# A clinic group in containers: PostgreSQL 15, three emotion-server replicas and HAProxy 2.6 in
# front with TLS (deploy/group/README.md). First the passwords and the certificate:
#   cp deploy/group/env.example deploy/group/.env      # then set both passwords in it
#   deploy/clinic/make-trial-cert.sh deploy/group/tls group.example.org
#   cat deploy/group/tls/server.crt deploy/group/tls/server.key > deploy/group/tls/emotion.pem
# then, from the repository's top folder:
#   docker compose -f deploy/group/compose.yaml up --build
# Clients connect to group.example.org:50051 (this host) with --ca deploy/group/tls/ca.crt.
# With Prometheus and Grafana (http://localhost:3000/; docs/operations.md, "Metrics"), add
# --profile monitoring to `up`.

# What the three replicas share; each adds its own --advertise address below.
x-replica: &replica
  build:
    context: ../..
    dockerfile: deploy/docker/Dockerfile
  image: emotion-server
  # The image's entrypoint names an SQLite file; a replica gives its own --db.
  entrypoint: ["emotion-server"]
  environment:
    # libpq reads it; the server never prints it.
    PGPASSWORD: ${EMOTION_DB_PASSWORD:?set EMOTION_DB_PASSWORD in deploy/group/.env}
  volumes:
    # The CA of HAProxy's certificate, for the calls one replica forwards to another through
    # its advertised address (--peer-ca).
    - ./tls/ca.crt:/etc/emotion/tls/ca.crt:ro
  networks:
    - back
  depends_on:
    postgres:
      condition: service_healthy
  healthcheck:
    # gRPC health service; emotionctl's `health` probes it.
    test: ["CMD", "emotionctl", "--server", "127.0.0.1:50051", "health"]
    interval: 10s
    timeout: 3s
    retries: 5
  restart: unless-stopped
  # SIGTERM: the replica hands its live sessions over at once (docs/operations.md).
  stop_grace_period: 30s

services:
  postgres:
    image: postgres:15
    environment:
      # The superuser's (postgres), for the administrator; the server has a role of its own,
      # made by postgres-init.sh on the first start.
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in deploy/group/.env}
      EMOTION_DB_PASSWORD: ${EMOTION_DB_PASSWORD:?set EMOTION_DB_PASSWORD in deploy/group/.env}
    volumes:
      - pgdata:/var/lib/postgresql/data
      - ./postgres-init.sh:/docker-entrypoint-initdb.d/emotion.sh:ro
    networks:
      - back
    healthcheck:
      # Over TCP: while the image runs its first-start scripts, it listens on its socket only.
      test: ["CMD", "pg_isready", "-h", "127.0.0.1", "-U", "emotion", "-d", "emotion"]
      interval: 5s
      timeout: 3s
      retries: 12
    restart: unless-stopped

  # The first replica to start applies the migrations; the others wait for its lock.
  replica1:
    <<: *replica
    command: ["--listen", "0.0.0.0:50051", "--allow-remote",
              "--db", "postgresql://emotion@postgres:5432/emotion", "--metrics-listen", "0.0.0.0:9464",
              "--advertise", "group.example.org:50061", "--peer-ca", "/etc/emotion/tls/ca.crt"]
  replica2:
    <<: *replica
    command: ["--listen", "0.0.0.0:50051", "--allow-remote",
              "--db", "postgresql://emotion@postgres:5432/emotion", "--metrics-listen", "0.0.0.0:9464",
              "--advertise", "group.example.org:50062", "--peer-ca", "/etc/emotion/tls/ca.crt"]
  replica3:
    <<: *replica
    command: ["--listen", "0.0.0.0:50051", "--allow-remote",
              "--db", "postgresql://emotion@postgres:5432/emotion", "--metrics-listen", "0.0.0.0:9464",
              "--advertise", "group.example.org:50063", "--peer-ca", "/etc/emotion/tls/ca.crt"]

  haproxy:
    image: haproxy:2.6
    # Starts as root to read the key, then runs as the image's haproxy user (haproxy.cfg,
    # global), so emotion.pem may stay mode 0600.
    user: root
    volumes:
      - ./haproxy.cfg:/usr/local/etc/haproxy/haproxy.cfg:ro
      - ./tls/emotion.pem:/etc/haproxy/emotion.pem:ro
    ports:
      - "50051:50051"   # the group
      - "50061:50061"   # replica1
      - "50062:50062"   # replica2
      - "50063:50063"   # replica3
    networks:
      front: {}
      back:
        # The replicas reach each other's advertised addresses through HAProxy, by this name.
        aliases:
          - group.example.org
    depends_on:
      - replica1
      - replica2
      - replica3
    restart: unless-stopped

  # Scrapes the replicas on the back network; only Grafana's page and Prometheus' are published,
  # on this host's loopback.
  prometheus:
    image: prom/prometheus:v2.45.0
    profiles: ["monitoring"]
    command: ["--config.file=/etc/prometheus/prometheus.yml"]
    volumes:
      - ../monitoring/prometheus-group.yml:/etc/prometheus/prometheus.yml:ro
      - ../monitoring/alerts.yml:/etc/prometheus/alerts.yml:ro
    networks: [front, back]
    ports:
      - "127.0.0.1:9090:9090"
    restart: unless-stopped
  grafana:
    image: grafana/grafana:10.0.3
    profiles: ["monitoring"]
    depends_on: [prometheus]
    volumes:
      - ../monitoring/grafana/provisioning:/etc/grafana/provisioning:ro
      - ../monitoring/grafana/dashboards:/var/lib/grafana/dashboards:ro
    networks: [front]
    ports:
      - "127.0.0.1:3000:3000"
    restart: unless-stopped

networks:
  # The published ports.
  front: {}
  # Plaintext HTTP/2 and the database: no way in from outside, and none out.
  back:
    internal: true

volumes:
  pgdata:
