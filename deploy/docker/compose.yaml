# The session server, the web portal (http://localhost:8080/) and a demo agent with the simulated
# player:
#   docker compose -f deploy/docker/compose.yaml up --build
# Then create accounts with emotionctl (docs/operations.md, "Containers").
services:
  server:
    build:
      context: ../..
      dockerfile: deploy/docker/Dockerfile
    image: emotion-server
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
    command: ["--server", "server:50051", "--listen", "0.0.0.0:8080", "--allow-remote"]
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
volumes:
  emotion-data:
secrets:
  player_token:
    file: ./player.token   # `emotionctl login` as the demo player, then copy its token file here
