#!/usr/bin/env bash
# The nightly backup of a running server's database, then the documented restore into a fresh
# server (docs/operations.md, "Backup and restore"): on SQLite the online backup
# (deploy/clinic/emotion-backup.sh), on PostgreSQL `pg_dump -Fc` and `pg_restore` into a new
# database. What was there at backup time comes back as it was (the accounts, the session with
# its feedback, the take's bytes), what came later does not.
# Usage: backup_restore_test.sh BUILD_DIR SOURCE_DIR [sqlite|postgresql]
set -euo pipefail
build=$1
src=$2
engine=${3:-sqlite}
server="$build/server/emotion-server"
ctl="$build/client/emotionctl/emotionctl"
agent="$build/capture-agent/emotion-agent"
dir=$(mktemp -d)
chmod 755 "$dir"
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [ "$engine" = postgresql ] && "$src/tests/support/postgres.sh" stop "$dir/pg" >/dev/null 2>&1
  rm -rf "$dir"
}
trap cleanup EXIT

fail() { echo "FAIL ($engine): $*" >&2; exit 1; }

case "$engine" in
  sqlite) db="$dir/emotion.db" ;;
  postgresql)
    "$src/tests/support/postgres.sh" start "$dir/pg" >/dev/null
    if [ -f "$dir/pg/missing" ]; then echo "skipped: $(cat "$dir/pg/missing")"; exit 77; fi
    cluster=$(cat "$dir/pg/conninfo")  # postgresql://emotion@127.0.0.1:PORT/postgres
    base=${cluster%/postgres}
    createdb -d "$cluster" emotion_live 2>/dev/null || createdb --maintenance-db="$cluster" emotion_live
    db="$base/emotion_live"
    ;;
  *) fail "unknown engine $engine" ;;
esac

server_pid=""
start_server() {
  rm -f "$dir/port"
  "$server" --listen 127.0.0.1:0 --db "$db" --port-file "$dir/port" \
    --insecure-fast-password-hashing >"$dir/server.log" 2>&1 &
  server_pid=$!
  pids+=("$server_pid")
  for _ in $(seq 1 200); do [ -s "$dir/port" ] && return 0; sleep 0.05; done
  cat "$dir/server.log" >&2
  fail "server did not start"
}
stop_server() { kill -TERM "$server_pid"; wait "$server_pid" || true; server_pid=""; }
ctl_as() {  # ctl_as TOKEN_NAME ARGS...
  local who=$1
  shift
  "$ctl" --server "127.0.0.1:$(cat "$dir/port")" --token-file "$dir/$who.token" "$@"
}

echo "admin-password-1" >"$dir/admin.pw"
echo "player-password-1" >"$dir/player.pw"
"$server" --create-admin admin --db "$db" --insecure-fast-password-hashing <"$dir/admin.pw" >/dev/null
start_server
ctl_as admin login --user admin --password-file "$dir/admin.pw" >/dev/null
ctl_as admin account create before-backup --role player --password-file "$dir/player.pw" >/dev/null
ctl_as player login --user before-backup --password-file "$dir/player.pw" >/dev/null

# One session performed to its end by the simulated player, so there is a take and feedback.
session=$(ctl_as player session start sun-salutation --mode live | sed -n 's/^session \([0-9]*\) started.*/\1/p')
[ -n "$session" ] || fail "no session started"
"$agent" --server "127.0.0.1:$(cat "$dir/port")" --token-file "$dir/player.token" --source sim \
  --spool "$dir/agent.spool" --speed 50 >"$dir/agent.log" 2>&1 &
agent_pid=$!
pids+=("$agent_pid")
for _ in $(seq 1 600); do
  ctl_as player session show "$session" | sed -n '2p' | grep -q finished && break
  sleep 0.1
done
kill "$agent_pid"
ctl_as admin session show "$session" | sed -n '2p' | grep -q finished || { cat "$dir/agent.log"; fail "the session did not finish"; }
ctl_as admin session show "$session" --json >"$dir/before.json"
ctl_as admin session export "$session" --format take -o "$dir/before.take" >/dev/null
grep -q '"overall"' "$dir/before.json" || fail "the session has no feedback"

# The backup runs while the server is up and serving.
case "$engine" in
  sqlite)
    backup=$("$src/deploy/clinic/emotion-backup.sh" "$db" "$dir/backups" 3)
    [ -s "$backup" ] || fail "no backup file"
    ;;
  postgresql)
    backup="$dir/emotion.dump"
    pg_dump -Fc -f "$backup" "$db"
    ;;
esac
ctl_as admin account create after-backup --role player --password-file "$dir/player.pw" >/dev/null
ctl_as admin patients | grep -q after-backup || fail "after-backup missing before the restore"
later=$(ctl_as player session start sun-salutation --mode calibrate | sed -n 's/^session \([0-9]*\) started.*/\1/p')
[ -n "$later" ] || fail "no second session"

# The restore as documented, into a fresh server.
stop_server
case "$engine" in
  sqlite)
    cp "$backup" "$db"
    rm -f "$db-wal" "$db-shm"
    ;;
  postgresql)
    createdb --maintenance-db="$cluster" emotion_restored
    pg_restore --no-owner -d "$base/emotion_restored" "$backup"
    db="$base/emotion_restored"
    ;;
esac
start_server
ctl_as admin login --user admin --password-file "$dir/admin.pw" >/dev/null
listing=$(ctl_as admin patients)
echo "$listing" | grep -q before-backup || fail "before-backup lost in the restore: $listing"
if echo "$listing" | grep -q after-backup; then fail "after-backup survived the restore"; fi
ctl_as admin session show "$session" --json >"$dir/after.json"
cmp -s "$dir/before.json" "$dir/after.json" || fail "the session and its feedback differ after the restore"
ctl_as admin session export "$session" --format take -o "$dir/after.take" >/dev/null
cmp -s "$dir/before.take" "$dir/after.take" || fail "the take's bytes differ after the restore"
if ctl_as admin session show "$later" >/dev/null 2>&1; then fail "the session after the backup survived"; fi
ctl_as player login --user before-backup --password-file "$dir/player.pw" >/dev/null ||
  fail "the player's password after the restore"

if [ "$engine" = sqlite ]; then
  [ "$(sqlite3 "$db" 'PRAGMA integrity_check;')" = ok ] || fail "integrity check"
  # Pruning keeps the newest KEEP copies.
  for _ in 1 2 3 4; do sleep 1.1; "$src/deploy/clinic/emotion-backup.sh" "$db" "$dir/backups" 3 >/dev/null; done
  [ "$(ls "$dir"/backups/emotion-*.db | wc -l)" = 3 ] || fail "pruning kept $(ls "$dir"/backups | wc -l)"
fi
echo "1 passed, 0 failed ($engine)"
