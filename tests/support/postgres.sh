#!/usr/bin/env bash
# The PostgreSQL cluster of a test run: `postgres.sh start STATE` makes one in a new temporary
# folder (initdb, then pg_ctl on a free loopback port) and writes its address to STATE/conninfo;
# `postgres.sh stop STATE` stops it and removes the folder, leaving nothing behind. ctest runs
# them as the fixture of the tests against PostgreSQL (tests/server/CMakeLists.txt).
#
# Run as root, the cluster belongs to an unprivileged user (postgres, or nobody), as PostgreSQL
# refuses to run as root. Without Debian's postgresql-15 the start writes STATE/missing instead,
# and every test that needs the cluster skips with that message (deploy/install-deps.sh installs
# it). The cluster is set up for tests: fsync off (a crash of the machine is not what they test);
# EMOTION_PG_FSYNC=on gives PostgreSQL's durable defaults instead, for benchmarks
# (docs/benchmarks.md).
set -euo pipefail
action=${1:?usage: postgres.sh start|stop STATE}
state=${2:?usage: postgres.sh start|stop STATE}
mkdir -p "$state"
state=$(cd "$state" && pwd)  # absolute: the start changes folder
self=$(readlink -f "$0")

bindir=""
for d in /usr/lib/postgresql/15/bin /usr/lib/postgresql/*/bin; do
  if [[ -x "$d/initdb" && -x "$d/pg_ctl" ]]; then bindir=$d; break; fi
done

as_owner() {
  if [[ $(id -u) -eq 0 ]]; then
    runuser -u "$owner" -- "$@"
  else
    "$@"
  fi
}

owner=$(id -un)
if [[ $(id -u) -eq 0 ]]; then
  if id postgres >/dev/null 2>&1; then owner=postgres; else owner=nobody; fi
fi

case "$action" in
  start)
    rm -f "$state/conninfo" "$state/missing"
    if [[ -z "$bindir" ]]; then
      echo "PostgreSQL 15 is not installed (initdb and pg_ctl not found in /usr/lib/postgresql/*/bin); run deploy/install-deps.sh" >"$state/missing"
      echo "postgres.sh: $(cat "$state/missing"); the PostgreSQL tests will skip"
      exit 0
    fi
    if [[ -f "$state/folder" ]]; then "$self" stop "$state" || true; fi
    fsync=${EMOTION_PG_FSYNC:-off}
    [[ $fsync == on || $fsync == off ]] || { echo "postgres.sh: EMOTION_PG_FSYNC is on or off" >&2; exit 2; }
    folder=$(mktemp -d /tmp/emotion-pg.XXXXXX)
    echo "$folder" >"$state/folder"
    chmod 755 "$folder"
    if [[ $(id -u) -eq 0 ]]; then chown "$owner" "$folder"; fi
    # The owner may not be allowed into the caller's folder (a checkout under /root).
    cd "$folder"
    as_owner "$bindir/initdb" -D "$folder/data" -U emotion --auth=trust -E UTF8 --no-locale \
      >"$folder/initdb.log" 2>&1 || { cat "$folder/initdb.log"; exit 1; }
    port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
    as_owner "$bindir/pg_ctl" -D "$folder/data" -l "$folder/server.log" -w -t 60 \
      -o "-p $port -k $folder -c listen_addresses=127.0.0.1 -c fsync=$fsync -c full_page_writes=$fsync -c max_connections=300" \
      start >/dev/null || { cat "$folder/server.log"; exit 1; }
    echo "postgresql://emotion@127.0.0.1:$port/postgres" >"$state/conninfo"
    echo "postgres.sh: PostgreSQL $("$bindir/postgres" --version | awk '{print $3}') on 127.0.0.1:$port in $folder"
    ;;
  stop)
    if [[ -f "$state/folder" ]]; then
      folder=$(cat "$state/folder")
      cd /
      if [[ -n "$bindir" && -d "$folder/data" ]]; then
        as_owner "$bindir/pg_ctl" -D "$folder/data" -m immediate -w stop >/dev/null 2>&1 || true
      fi
      rm -rf "$folder"
    fi
    rm -f "$state/folder" "$state/conninfo" "$state/missing"
    ;;
  *)
    echo "usage: postgres.sh start|stop STATE" >&2
    exit 2
    ;;
esac
