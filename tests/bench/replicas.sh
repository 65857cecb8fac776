#!/usr/bin/env bash
# One server on SQLite, one on PostgreSQL, three replicas on PostgreSQL, side by side in one run
# (docs/benchmarks.md, "Replicas"): for each number of sessions, load_generator --process against
# an SQLite file, then --replicas 1 and --replicas 3 against a PostgreSQL cluster of its own with
# PostgreSQL's durable defaults (fsync on, synchronous_commit on), alternating, ROUNDS times. A
# replica is emotion-server with --advertise, so its sessions run under leases; with three,
# session i runs on replica i % 3. Each run's report goes to standard output as it comes, then a
# table of them all: p99, lost, unacked, the servers' processor time per frame while the frames
# streamed (summed over the replicas) and PostgreSQL's, the servers' complaints (lines of standard
# error that say "failed", such as a deadlock PostgreSQL broke) and how much of the machine other
# processes took meanwhile (a compiler, a test run: the noise).
#   tests/bench/replicas.sh BUILD "SESSIONS..." [SECONDS] [ROUNDS]
set -euo pipefail
usage='usage: replicas.sh BUILD "SESSIONS..." [SECONDS] [ROUNDS]'
build=${1:?$usage}
sessions=${2:?$usage}
seconds=${3:-10}
rounds=${4:-1}
here=$(cd "$(dirname "$0")/../.." && pwd)
state=$(mktemp -d /tmp/emotion-bench-pg.XXXXXX)
rows=$(mktemp /tmp/emotion-bench-rows.XXXXXX)
errors=$(mktemp /tmp/emotion-bench-errors.XXXXXX)
trap '"$here/tests/support/postgres.sh" stop "$state" >/dev/null; rm -rf "$state" "$rows" "$errors"' EXIT
EMOTION_PG_FSYNC=on "$here/tests/support/postgres.sh" start "$state"
cluster=$(cat "$state/conninfo")

# run NAME ARGS...: one load_generator run, its report shown and its row kept.
run() {
  local name=$1
  shift
  local load out failed
  load=$(cut -d' ' -f1 /proc/loadavg)
  echo "== $n sessions, $name (round $r, load $load, $(date -u +%H:%M:%S) UTC)"
  out=$("$build/tests/bench/load_generator" --sessions "$n" --seconds "$seconds" "$@" 2>"$errors") || true
  echo "$out"
  # What the servers and the generator said, but for the servers' starts and stops.
  grep -v -e '^emotion-server: listening on' -e '^emotion-server: stopp' -e '^Terminated)$' \
    "$errors" | sed 's/^/stderr: /' || true
  failed=$(grep -c 'failed' "$errors" || true)
  echo "$out" | awk -v name="$name" -v n="$n" -v r="$r" -v failed="$failed" '
    /^sessions / {
      for (i = 1; i < NF; ++i) {
        if ($i == "lost") lost = $(i + 1)
        if ($i == "unacked") unacked = $(i + 1)
        if ($i == "p99") p99 = $(i + 1)
      }
      verdict = $NF
    }
    /^while streaming: (relay )?server / {
      for (i = 1; i < NF; ++i) if ($i == "server") { server = $(i + 1); server_cores = $(i + 5) }
    }
    /^while streaming: postgresql / { database = $4; database_cores = $8 }
    /^while streaming: machine / { others = $7 }
    END {
      if (verdict == "") {
        printf "| %s | %s | %s | did not run | | | | | | %s | |\n", name, n, r, failed
        exit
      }
      gsub(/[(),]/, "", server_cores); gsub(/[(),]/, "", database_cores)
      printf "| %s | %s | %s | %s ms | %s | %s | %s us (%s) | %s | %s | %s | %s |\n", name, n, r,
             p99, lost, unacked, server, server_cores,
             database == "" ? "" : database " us (" database_cores ")", verdict, failed, others
    }' >>"$rows"
}

echo "replicas.sh: started $(date -u '+%Y-%m-%d %H:%M:%S') UTC"
for n in $sessions; do
  for ((r = 1; r <= rounds; ++r)); do
    run "SQLite, 1 server" --process
    run "PostgreSQL, 1 replica" --replicas 1 --db "$cluster"
    run "PostgreSQL, 3 replicas" --replicas 3 --db "$cluster"
  done
done
echo "replicas.sh: ended $(date -u '+%Y-%m-%d %H:%M:%S') UTC"
# The errors PostgreSQL logged (a deadlock names both statements there), if any.
grep -A 6 ' ERROR: ' "$(cat "$state/folder")/server.log" | sed 's/^/postgresql: /' || true
echo
echo "| configuration | sessions | round | p99 | lost | unacked | server per frame (cores) | PostgreSQL per frame (cores) | p99 < 20 ms, nothing lost | \"failed\" | other processes (cores) |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
cat "$rows"
