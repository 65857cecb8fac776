#!/usr/bin/env bash
# Online backup of a running server's database, then the documented restore (docs/operations.md,
# "Backup and restore"): what was there at backup time comes back, what came later does not.
# Usage: backup_restore_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
server="$build/server/emotion-server"
ctl="$build/client/emotionctl/emotionctl"
dir=$(mktemp -d)
pid=""
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$dir"' EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }

start_server() {
  rm -f "$dir/port"
  "$server" --listen 127.0.0.1:0 --db "$dir/emotion.db" --port-file "$dir/port" \
    --insecure-fast-password-hashing > "$dir/server.log" 2>&1 &
  pid=$!
  for _ in $(seq 1 200); do [ -s "$dir/port" ] && return 0; sleep 0.05; done
  cat "$dir/server.log" >&2
  fail "server did not start"
}
stop_server() { kill -TERM "$pid"; wait "$pid" || true; pid=""; }
ctl_admin() { "$ctl" --server "127.0.0.1:$(cat "$dir/port")" --token-file "$dir/token" "$@"; }

echo "admin-password-1" > "$dir/admin.pw"
echo "player-password-1" > "$dir/player.pw"
"$server" --create-admin admin --db "$dir/emotion.db" --insecure-fast-password-hashing < "$dir/admin.pw" >/dev/null
start_server
ctl_admin login --user admin --password-file "$dir/admin.pw" >/dev/null
ctl_admin account create before-backup --role player --password-file "$dir/player.pw" >/dev/null

# The backup runs while the server is up and serving.
backup=$("$src/deploy/clinic/emotion-backup.sh" "$dir/emotion.db" "$dir/backups" 3)
[ -s "$backup" ] || fail "no backup file"
ctl_admin account create after-backup --role player --password-file "$dir/player.pw" >/dev/null
ctl_admin patients | grep -q after-backup || fail "after-backup missing before restore"

# Restore as documented: stop, copy over, remove the old WAL and shared memory, start.
stop_server
cp "$backup" "$dir/emotion.db"
rm -f "$dir/emotion.db-wal" "$dir/emotion.db-shm"
start_server
ctl_admin login --user admin --password-file "$dir/admin.pw" >/dev/null
listing=$(ctl_admin patients)
echo "$listing" | grep -q before-backup || fail "before-backup lost in the restore: $listing"
if echo "$listing" | grep -q after-backup; then fail "after-backup survived the restore"; fi
[ "$(sqlite3 "$dir/emotion.db" 'PRAGMA integrity_check;')" = ok ] || fail "integrity check"

# Pruning keeps the newest KEEP copies.
for _ in 1 2 3 4; do sleep 1.1; "$src/deploy/clinic/emotion-backup.sh" "$dir/emotion.db" "$dir/backups" 3 >/dev/null; done
[ "$(ls "$dir"/backups/emotion-*.db | wc -l)" = 3 ] || fail "pruning kept $(ls "$dir"/backups | wc -l)"
echo "1 passed, 0 failed"
