#!/usr/bin/env bash
# Online backup of the server's SQLite database while it runs (SQLite's backup API through the
# sqlite3 shell's .backup), checked with PRAGMA integrity_check, oldest copies pruned.
# Usage: deploy/clinic/emotion-backup.sh DB BACKUP_DIR [KEEP]
# Restore: docs/operations.md ("Backup and restore"), performed by tests/deploy/backup_test.sh.
set -euo pipefail
db=${1:?usage: emotion-backup.sh DB BACKUP_DIR [KEEP]}
dir=${2:?usage: emotion-backup.sh DB BACKUP_DIR [KEEP]}
keep=${3:-14}
[ -f "$db" ] || { echo "emotion-backup: no database at $db" >&2; exit 1; }
mkdir -p "$dir"
stamp=$(date -u +%Y%m%dT%H%M%SZ)
tmp="$dir/.emotion-$stamp.db.partial"
out="$dir/emotion-$stamp.db"
sqlite3 "$db" ".timeout 10000" ".backup '$tmp'"
check=$(sqlite3 "$tmp" "PRAGMA integrity_check;")
if [ "$check" != "ok" ]; then
  rm -f "$tmp"
  echo "emotion-backup: the copy failed its integrity check: $check" >&2
  exit 1
fi
mv "$tmp" "$out"
echo "$out"
# Keep the newest $keep copies.
ls -1t "$dir"/emotion-*.db 2>/dev/null | tail -n +$((keep + 1)) | xargs -r rm -f
