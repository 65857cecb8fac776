#!/usr/bin/env bash
# Installs the session server and the therapists' web portal on a clinic machine (run as root)
# from a build folder.
# Usage: deploy/clinic/install.sh [BUILD_DIR] [HOSTNAME]
set -euo pipefail
build=${1:-build}
host=${2:-$(hostname -f)}
here=$(cd "$(dirname "$0")" && pwd)
id emotion >/dev/null 2>&1 || useradd --system --home /var/lib/emotion --shell /usr/sbin/nologin emotion
install -m 0755 "$build/server/emotion-server" "$build/client/web/emotion-web" "$build/client/emotionctl/emotionctl" \
        /usr/local/bin/
install -d -m 0755 /usr/local/lib/emotion
install -m 0755 "$here/emotion-backup.sh" /usr/local/lib/emotion/
install -d -m 0750 -o root -g emotion /etc/emotion /etc/emotion/tls
[ -f /etc/emotion/server.conf ] || install -m 0640 -g emotion "$here/server.conf" /etc/emotion/
[ -f /etc/emotion/web.conf ] || install -m 0640 -g emotion "$here/web.conf" /etc/emotion/
if [ ! -f /etc/emotion/tls/server.crt ]; then
  "$here/make-trial-cert.sh" /etc/emotion/tls "$host"
  chgrp emotion /etc/emotion/tls/server.key && chmod 0640 /etc/emotion/tls/server.key
fi
install -d -m 0750 -o emotion -g emotion /var/backups/emotion
install -m 0644 "$here/logrotate.conf" /etc/logrotate.d/emotion
install -m 0644 "$here/emotion-server.service" "$here/emotion-web.service" "$here/emotion-backup.service" \
        "$here/emotion-backup.timer" /etc/systemd/system/
systemctl daemon-reload
systemctl enable --now emotion-server.service emotion-web.service emotion-backup.timer
echo "Running. Create the first admin:"
echo "  sudo -u emotion emotion-server --create-admin NAME --db /var/lib/emotion/emotion.db"
echo "The portal: https://$host:8443/ (the browsers need /etc/emotion/tls/ca.crt as a trusted CA)"
