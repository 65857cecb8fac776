# The session server (and the web portal, emotion-web) in a container (Debian 12). Build from the
# repository's top folder:
#   docker build -f deploy/docker/Dockerfile -t emotion-server .
# The build stage installs exactly what deploy/install-deps.sh installs, so the two cannot drift.
FROM debian:12 AS build
RUN apt-get update -q && apt-get install -y -q --no-install-recommends ca-certificates sudo
WORKDIR /src
COPY deploy/install-deps.sh deploy/install-deps.sh
RUN deploy/install-deps.sh
COPY . .
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DEMOTION_BUILD_CLIENT=OFF -DEMOTION_BUILD_TESTS=OFF \
 && cmake --build /build --target emotion-server emotion-agent emotionctl emotion-web

# Runtime: the shared libraries the programs link (libpq for --db postgresql://...), the sqlite3
# shell for backups, nothing else.
FROM debian:12
RUN apt-get update -q \
 && apt-get install -y -q --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libsqlite3-0 libpq5 libsodium23 libusb-1.0-0 libssl3 \
      libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libsystemd0 sqlite3 ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --home /var/lib/emotion --create-home emotion
COPY --from=build /build/server/emotion-server /build/capture-agent/emotion-agent \
     /build/client/emotionctl/emotionctl /build/client/web/emotion-web /usr/local/bin/
COPY deploy/clinic/emotion-backup.sh /usr/local/lib/emotion/emotion-backup.sh
USER emotion
VOLUME /var/lib/emotion
EXPOSE 50051 8080 9464 9465
# Inside a container the published port is the boundary: listen on all interfaces. Give TLS
# files with --tls-cert/--tls-key (mounted under /etc/emotion/tls) for anything beyond a trial.
ENTRYPOINT ["emotion-server", "--db", "/var/lib/emotion/emotion.db"]
CMD ["--listen", "0.0.0.0:50051", "--allow-remote"]
