#!/usr/bin/env bash
# The server on SQLite and on PostgreSQL side by side, in one run (docs/benchmarks.md, "SQLite
# and PostgreSQL"): for each number of sessions, load_generator --process against an SQLite file,
# then against a PostgreSQL cluster of its own with PostgreSQL's durable defaults (fsync on,
# synchronous_commit on), alternating, ROUNDS times. With --db the generator also prints the
# processor time PostgreSQL's own processes took while the frames streamed.
#   tests/bench/storage_engines.sh BUILD "SESSIONS..." [SECONDS] [ROUNDS]
set -euo pipefail
build=${1:?usage: storage_engines.sh BUILD "SESSIONS..." [SECONDS] [ROUNDS]}
sessions=${2:?usage: storage_engines.sh BUILD "SESSIONS..." [SECONDS] [ROUNDS]}
seconds=${3:-10}
rounds=${4:-1}
here=$(cd "$(dirname "$0")/../.." && pwd)
state=$(mktemp -d /tmp/emotion-bench-pg.XXXXXX)
trap '"$here/tests/support/postgres.sh" stop "$state" >/dev/null; rm -rf "$state"' EXIT
EMOTION_PG_FSYNC=on "$here/tests/support/postgres.sh" start "$state"
cluster=$(cat "$state/conninfo")

for n in $sessions; do
  for ((r = 1; r <= rounds; ++r)); do
    echo "== $n sessions, SQLite (round $r)"
    "$build/tests/bench/load_generator" --sessions "$n" --seconds "$seconds" --process
    echo "== $n sessions, PostgreSQL (round $r)"
    "$build/tests/bench/load_generator" --sessions "$n" --seconds "$seconds" --process --db "$cluster"
  done
done
