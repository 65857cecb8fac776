#!/usr/bin/env bash
# Installs E-Motion for one home player from a build folder: programs into ~/.local/bin, the
# systemd user units, the desktop entry; the udev rule when run with sudo rights.
# Usage: deploy/home/install.sh [BUILD_DIR]
set -euo pipefail
build=${1:-build}
here=$(cd "$(dirname "$0")" && pwd)
bin="$HOME/.local/bin"
mkdir -p "$bin" "$HOME/.config/systemd/user" "$HOME/.local/share/applications" \
         "$HOME/.local/share/emotion" "$HOME/.config/emotion"
install -m 0755 "$build/server/emotion-server" "$build/capture-agent/emotion-agent" \
        "$build/client/render/emotion-client" "$build/client/emotionctl/emotionctl" \
        "$build/client/web/emotion-web" "$bin/"
install -m 0644 "$here/emotion-server.service" "$here/emotion-agent.service" "$here/emotion-web.service" \
        "$here/emotion-reminder.service" "$here/emotion-reminder.timer" "$HOME/.config/systemd/user/"
install -m 0644 "$here/emotion-client.desktop" "$HOME/.local/share/applications/"
if [ -w /etc/udev/rules.d ] || sudo -n true 2>/dev/null; then
  ${SUDO:-sudo} install -m 0644 "$here/60-emotion-xsens.rules" /etc/udev/rules.d/
  ${SUDO:-sudo} udevadm control --reload || true
fi
systemctl --user daemon-reload
systemctl --user enable --now emotion-server.service emotion-web.service emotion-reminder.timer
echo "Installed. Create your account: emotion-server --create-admin $USER --db ~/.local/share/emotion/emotion.db"
echo "then: systemctl --user enable --now emotion-agent.service"
echo "Your sessions in a browser: http://127.0.0.1:8080/"
echo "Reminders from 18:00 while a session is due: emotionctl reminder on HH:MM to choose the time, off to stop"
