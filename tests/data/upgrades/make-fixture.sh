#!/usr/bin/env bash
# Makes the upgrade test's fixture for one released version (tests/data/upgrades/README.md):
#
#   make-fixture.sh OLD_SOURCE OLD_BUILD BUILD OUT [postgresql://.../DATABASE]
#
# OLD_SOURCE is a checkout of the release (git worktree add --detach DIR COMMIT), OLD_BUILD its
# build with emotion-server and emotion-agent built, BUILD today's build with emotionctl and
# upgrade_snapshot. The release's server makes the database: an admin, a therapist, two patients
# assigned to them, a routine uploaded and assigned, a live session played to the end by the
# release's simulated player (at 25 Hz, to keep the file small) and a second one ended early.
# Today's emotionctl drives it, as docs/server.md "Versions" says it may. OUT gets the database,
# xz-compressed (emotion.db.xz; or, given a PostgreSQL database, which must be empty,
# emotion.dump.xz: pg_dump's custom format, as the nightly backup makes it) and snapshot.txt, what
# the release's server serves of it.
set -euo pipefail
old_source=$(cd "${1:?OLD_SOURCE}" && pwd)
old_build=$(cd "${2:?OLD_BUILD}" && pwd)
old_server=$old_build/server/emotion-server
old_agent=$old_build/capture-agent/emotion-agent
build=$(cd "${3:?BUILD}" && pwd)
out=${4:?OUT}
pg=${5:-}
mkdir -p "$out"
out=$(cd "$out" && pwd)
ctl_bin=$build/client/emotionctl/emotionctl
snapshot_bin=$build/tests/server/upgrade_snapshot

work=$(mktemp -d)
server_pid=""
agent_pid=""
stop() {
  for p in $agent_pid $server_pid; do kill -TERM "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; done
  agent_pid=""
  server_pid=""
}
trap 'stop; rm -rf "$work"' EXIT

password=$work/password
echo "upgrade fixture password" > "$password"
db=${pg:-$work/emotion.db}

start_server() {  # start_server DB
  rm -f "$work/port"
  "$old_server" --listen 127.0.0.1:0 --db "$1" --port-file "$work/port" >>"$work/server.log" 2>&1 &
  server_pid=$!
  for _ in $(seq 1 300); do
    [ -s "$work/port" ] && break
    kill -0 "$server_pid" 2>/dev/null || { cat "$work/server.log" >&2; exit 1; }
    sleep 0.1
  done
  server=127.0.0.1:$(cat "$work/port")
}
ctl() {  # ctl WHO ARGS...
  local who=$1
  shift
  "$ctl_bin" --server "$server" --token-file "$work/$who.token" "$@"
}
login() { ctl "$1" login --user "upgrade-$1" --password-file "$password" >/dev/null; }
wait_for() {  # wait_for WHO SESSION STATE: until `session show` says STATE
  for _ in $(seq 1 600); do
    case "$(ctl "$1" session show "$2" | sed -n 2p)" in *"$3"*) return 0 ;; esac
    sleep 0.5
  done
  echo "make-fixture: session $2 never became $3; see $work/agent.log" >&2
  exit 1
}
session_of() { sed -n 's/^session \([0-9]*\) started.*/\1/p'; }

"$old_server" --create-admin upgrade-admin --db "$db" < "$password" >/dev/null
start_server "$db"
login admin
ctl admin account create upgrade-therapist --role therapist --password-file "$password" >/dev/null
ctl admin account create upgrade-player --role player --password-file "$password" >/dev/null
ctl admin account create upgrade-player-2 --role player --password-file "$password" >/dev/null
ctl admin assign upgrade-therapist upgrade-player >/dev/null
ctl admin assign upgrade-therapist upgrade-player-2 >/dev/null
login therapist
login player
login player-2

# A routine of the therapist's: the release's own sun salutation under another name.
sed -e 's/^routine sun-salutation$/routine upgrade-reach/' -e 's/^title .*/title Reach (upgrade fixture)/' -e 's/^rate_hz .*/rate_hz 25/' \
  "$old_source/common/routines/sun-salutation.routine" > "$work/reach.routine"
ctl therapist routine upload "$work/reach.routine" >/dev/null
ctl therapist routine assign upgrade-player upgrade-reach >/dev/null

# The first patient's live session, to the end, at 20 times real time.
first=$(ctl player session start sun-salutation --mode live | session_of)
"$old_agent" --server "$server" --token-file "$work/player.token" --speed 20 \
  --source "sim:fault=shoulder_l.elevation:-12@2+11,noise=0.3,rate=25" --spool "$work/agent.spool" \
  >"$work/agent.log" 2>&1 &
agent_pid=$!
wait_for player "$first" finished
kill -TERM "$agent_pid" 2>/dev/null || true
wait "$agent_pid" 2>/dev/null || true
agent_pid=""

# The second patient's, ended after a few seconds.
second=$(ctl player-2 session start sun-salutation --mode live | session_of)
"$old_agent" --server "$server" --token-file "$work/player-2.token" --speed 4 \
  --source "sim:noise=0.3,rate=25" --spool "$work/agent-2.spool" >>"$work/agent.log" 2>&1 &
agent_pid=$!
sleep 4
kill -TERM "$agent_pid" 2>/dev/null || true
wait "$agent_pid" 2>/dev/null || true
agent_pid=""
ctl player-2 session end "$second" >/dev/null
wait_for player-2 "$second" ended
stop

if [ -n "$pg" ]; then
  # Uncompressed, then xz: a third the size of pg_dump's own compression of these floats.
  pg_dump --format=custom --compress=0 --no-owner --no-privileges --dbname="$pg" --file="$work/emotion.dump"
  xz -9e -T1 --stdout "$work/emotion.dump" > "$out/emotion.dump.xz"
  start_server "$pg"
else
  # The server's last connection checkpointed the WAL into the file; nothing else belongs to it.
  [ ! -s "$db-wal" ] || { echo "make-fixture: $db-wal is not empty after the server stopped" >&2; exit 1; }
  xz -9e -T1 --stdout "$db" > "$out/emotion.db.xz"
  cp "$db" "$work/read.db"
  start_server "$work/read.db"
fi
"$snapshot_bin" --server "$server" --admin upgrade-admin --password-file "$password" -o "$out/snapshot.txt"
stop
echo "make-fixture: $out ($(git -C "$old_source" describe --always --dirty), sessions $first and $second)"
