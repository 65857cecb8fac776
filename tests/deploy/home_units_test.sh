#!/usr/bin/env bash
# The home install's systemd user units (deploy/home/), checked by systemd's own reader as a
# user manager reads them (systemd-analyze verify --user): with the programs where
# deploy/home/install.sh puts them, in a home of its own. The reminder timer elapses every
# quarter of an hour; a unit broken on purpose is refused, so the check is one that can fail.
# Usage: home_units_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "${1:?usage: home_units_test.sh BUILD_DIR SOURCE_DIR}" && pwd)
src=$(cd "${2:?usage: home_units_test.sh BUILD_DIR SOURCE_DIR}" && pwd)
command -v systemd-analyze >/dev/null || { echo "skipped: no systemd-analyze"; exit 77; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export HOME=$work/home XDG_RUNTIME_DIR=$work/run
mkdir -p "$HOME/.local/bin" "$HOME/.local/share/emotion" "$XDG_RUNTIME_DIR" "$work/units"
chmod 700 "$XDG_RUNTIME_DIR"
for program in server/emotion-server capture-agent/emotion-agent client/render/emotion-client \
               client/emotionctl/emotionctl client/web/emotion-web; do
  [ -x "$build/$program" ] && ln -s "$build/$program" "$HOME/.local/bin/"
done
cp "$src"/deploy/home/*.service "$src"/deploy/home/*.timer "$work/units/"
cd "$work/units"

fail() { echo "FAIL: $*" >&2; exit 1; }
verify() { systemd-analyze verify --user "$@" 2>&1; }

# Each unit whose programs this build has; the reminder's needs emotionctl and emotion-client.
units=(emotion-reminder.timer emotion-reminder.service)
[ -x "$HOME/.local/bin/emotion-server" ] && units+=(emotion-server.service)
[ -x "$HOME/.local/bin/emotion-agent" ] && units+=(emotion-agent.service)
out=$(verify "${units[@]}") || fail "systemd-analyze verify: $out"
[ -z "$out" ] || fail "systemd-analyze verify said: $out"

# Every quarter of an hour, on the quarter.
calendar=$(sed -n 's/^OnCalendar=//p' emotion-reminder.timer)
[ -n "$calendar" ] || fail "the timer has no OnCalendar"
elapses=$(systemd-analyze calendar --iterations=3 "$calendar" |
  sed -n 's/^ *\(Next elapse\|Iter\. #[0-9]*\): *[A-Za-z]* [0-9-]* \([0-9:]*\).*/\2/p')
[ "$(echo "$elapses" | wc -l)" = 3 ] || fail "three elapses expected: $elapses"
previous=""
for t in $elapses; do
  minute=${t:3:2}; second=${t:6:2}
  [ "$second" = 00 ] || fail "$t is not on a minute"
  case $minute in 00|15|30|45) ;; *) fail "$t is not on a quarter" ;; esac
  if [ -n "$previous" ]; then
    gap=$(( ($(date -ud "1970-01-01 $t" +%s) - $(date -ud "1970-01-01 $previous" +%s) + 86400) % 86400 ))
    [ "$gap" = 900 ] || fail "$previous to $t is not 15 minutes"
  fi
  previous=$t
done

# The service's command is emotionctl's reminder check, with a client to start.
grep -q '^ExecStart=%h/.local/bin/emotionctl reminder check ' emotion-reminder.service ||
  fail "the service does not run emotionctl reminder check"
grep -q '^KillMode=process$' emotion-reminder.service || fail "Start now's client would be killed"
"$HOME/.local/bin/emotionctl" help remote | grep -q 'reminder check' || fail "emotionctl has no reminder check"

# Broken on purpose: an elapse systemd cannot read, and a program that is not there. The copies
# name the reminder's service, and pass before they are broken.
sed 's/^\[Timer\]$/[Timer]\nUnit=emotion-reminder.service/' emotion-reminder.timer > copy.timer
out=$(verify copy.timer emotion-reminder.service) || fail "the timer's copy: $out"
sed 's/^OnCalendar=.*/OnCalendar=every quarter/' copy.timer > broken.timer
! verify broken.timer emotion-reminder.service >/dev/null || fail "a bad OnCalendar passed"
sed 's|emotionctl reminder|emotionctl-missing reminder|' emotion-reminder.service > broken.service
! verify broken.service >/dev/null || fail "a missing program passed"
echo "home units: ${units[*]} verified; the reminder every 15 minutes"
