#!/usr/bin/env bash
# The Debian packages (deploy/debian/packaging.cmake) installed on this machine as root, then
# purged: the system user, the configuration kept across an upgrade, the server and the portal
# started as the packages set them up (without systemd, as in a container: by the units' own
# command lines), an admin signed in through both, the database left alone by an upgrade and by
# the purge. Exit 77 (skipped) when not root, or when E-Motion is installed here already.
# Usage: package_test.sh BUILD_DIR
set -euo pipefail
build=$(cd "${1:?usage: package_test.sh BUILD_DIR}" && pwd)
packages=(emotion-server emotion-web emotion-agent emotionctl)

skip() { echo "package test skipped: $*"; exit 77; }
[ "$(id -u)" = 0 ] || skip "installing packages needs root"
command -v dpkg >/dev/null && command -v cpack >/dev/null || skip "no dpkg or cpack"
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q installed && skip "$p is installed here"
done
for path in /etc/emotion /var/lib/emotion /var/log/emotion /var/backups/emotion; do
  [ -e "$path" ] && skip "$path exists: this machine has E-Motion data"
done
had_user=0
id emotion >/dev/null 2>&1 && had_user=1

work=$(mktemp -d)
pids=()
stop_all() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  done
  pids=()
}
cleanup() {
  stop_all
  dpkg --purge "${packages[@]}" >/dev/null 2>&1 || true
  rm -rf /var/lib/emotion /var/backups/emotion /var/log/emotion /etc/emotion
  [ "$had_user" = 1 ] || userdel emotion || echo "package test: could not remove the emotion user" >&2
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAILED: $*" >&2; exit 1; }

# The packages: one per program group, Debian's libraries as dependencies, the conffiles.
(cd "$build" && cpack -G DEB -B "$work/debs" >/dev/null)
debs=("$work"/debs/*.deb)
[ ${#debs[@]} = 4 ] || fail "four packages, not ${#debs[@]}: ${debs[*]}"
server_deb=$(ls "$work"/debs/emotion-server_*.deb)
dpkg-deb -f "$server_deb" Depends | grep -q 'libgrpc++1.51' || fail "emotion-server depends on Debian's gRPC"
dpkg-deb -I "$server_deb" conffiles | grep -qx /etc/emotion/server.conf || fail "server.conf is a conffile"
dpkg-deb -c "$server_deb" | grep -q ' ./usr/lib/systemd/system/emotion-server.service$' ||
  fail "emotion-server has its unit"

dpkg -i "${debs[@]}" >"$work/install.log" 2>&1 || { cat "$work/install.log"; fail "dpkg -i"; }
id emotion >/dev/null || fail "the emotion user"
[ "$(stat -c %U:%a /var/lib/emotion)" = emotion:750 ] || fail "/var/lib/emotion is the user's, 0750"
[ -f /etc/emotion/tls/server.crt ] || fail "a trial certificate"
[ "$(stat -c %G:%a /etc/emotion/tls/server.key)" = emotion:640 ] || fail "the key readable by the group only"
grep -q '^ExecStart=/usr/bin/emotion-server ' /usr/lib/systemd/system/emotion-server.service ||
  fail "the unit starts /usr/bin/emotion-server"
grep -q '^ExecStart=/usr/bin/emotion-agent ' /usr/lib/systemd/user/emotion-agent.service ||
  fail "the agent's user unit starts /usr/bin/emotion-agent"
grep -q '^ExecStart=/usr/bin/emotionctl reminder check .*--client "/usr/bin/emotion-client ' \
  /usr/lib/systemd/user/emotion-reminder.service || fail "the reminder's unit runs /usr/bin/emotionctl"
[ -f /usr/lib/systemd/user/emotion-reminder.timer ] || fail "the reminder's timer"
[ -f /usr/lib/udev/rules.d/60-emotion-xsens.rules ] || fail "the udev rule"
for program in emotion-server emotion-web emotion-agent emotion-client emotionctl; do
  command -v "$program" | grep -qx "/usr/bin/$program" || fail "$program in /usr/bin"
done

# The server and the portal as their units start them, from the installed configuration, on
# free ports instead of the configured ones, as the emotion user.
start() {  # start NAME PORT_FILE COMMAND...
  local name=$1 port_file=$2
  shift 2
  setpriv --reuid=emotion --regid=emotion --init-groups -- "$@" >"$work/$name.log" 2>&1 &
  pids+=($!)
  for _ in $(seq 100); do [ -s "$port_file" ] && return 0; sleep 0.1; done
  cat "$work/$name.log"
  fail "$name did not start"
}
# setpriv execs the program itself, so a pid of `start` is the program's (a kill reaches it).
as_emotion() { setpriv --reuid=emotion --regid=emotion --init-groups -- "$@"; }
install -d -o emotion "$work/run"
chmod 0755 "$work"
run_server() {
  rm -f "$work/run/server.port"
  (set -a; . /etc/emotion/server.conf
   start server "$work/run/server.port" /usr/bin/emotion-server --listen 127.0.0.1:0 --db "$EMOTION_DB" \
     --tls-cert "$EMOTION_TLS_CERT" --tls-key "$EMOTION_TLS_KEY" --port-file "$work/run/server.port" \
     --insecure-fast-password-hashing
   echo "${pids[-1]}" >"$work/server.pid")
  pids+=("$(cat "$work/server.pid")")
}
run_server
printf 'admin-password-1\n' | as_emotion /usr/bin/emotion-server --create-admin admin \
  --db /var/lib/emotion/emotion.db --insecure-fast-password-hashing >/dev/null
printf 'admin-password-1\n' >"$work/password"
ctl() { emotionctl --server "localhost:$(cat "$work/run/server.port")" --ca /etc/emotion/tls/ca.crt \
          --token-file "$work/token" "$@"; }
ctl login --user admin --password-file "$work/password" >/dev/null || fail "emotionctl login over TLS"
ctl whoami | grep -q admin || fail "emotionctl whoami"

(set -a; . /etc/emotion/web.conf
 start web "$work/run/web.port" /usr/bin/emotion-web --server "localhost:$(cat "$work/run/server.port")" \
   --ca "$EMOTION_WEB_CA" --listen 127.0.0.1:0 --tls-cert "$EMOTION_TLS_CERT" \
   --tls-key "$EMOTION_TLS_KEY" --port-file "$work/run/web.port"
 echo "${pids[-1]}" >"$work/web.pid")
pids+=("$(cat "$work/web.pid")")
portal="https://localhost:$(cat "$work/run/web.port")"
curl_portal() { curl -sS --cacert /etc/emotion/tls/ca.crt -c "$work/cookies" -b "$work/cookies" "$@"; }
form=$(curl_portal "$portal/login")
csrf=$(printf '%s' "$form" | sed -n 's/.*name="csrf" value="\([^"]*\)".*/\1/p' | head -1)
[ -n "$csrf" ] || fail "the sign-in form has its CSRF token"
code=$(curl_portal -o /dev/null -w '%{http_code}' --data-urlencode "csrf=$csrf" \
  --data-urlencode name=admin --data-urlencode password=admin-password-1 "$portal/login")
[ "$code" = 303 ] || fail "signing in to the portal: $code"
curl_portal "$portal/admin" | grep -q 'admin' || fail "the admin page after signing in"

# An upgrade (the same packages again) keeps a changed configuration and the database.
kill "$(cat "$work/server.pid")"
for _ in $(seq 100); do kill -0 "$(cat "$work/server.pid")" 2>/dev/null || break; sleep 0.1; done
echo "# changed by the clinic" >>/etc/emotion/server.conf
dpkg -i "${debs[@]}" >"$work/upgrade.log" 2>&1 || { cat "$work/upgrade.log"; fail "dpkg -i again"; }
grep -q '^# changed by the clinic$' /etc/emotion/server.conf || fail "the changed server.conf kept"
run_server
ctl login --user admin --password-file "$work/password" >/dev/null || fail "the admin after the upgrade"

# The purge takes the programs and leaves the clinic's database.
stop_all
dpkg --purge "${packages[@]}" >"$work/purge.log" 2>&1 || { cat "$work/purge.log"; fail "dpkg --purge"; }
[ ! -e /usr/bin/emotion-server ] || fail "the purge removed the programs"
[ ! -e /etc/emotion/server.conf ] || fail "the purge removed the configuration"
[ -f /var/lib/emotion/emotion.db ] || fail "the purge left the database"
echo "packages: installed, served, upgraded and purged"
