#!/usr/bin/env bash
# The main job behind `make demo`: a whole live session of the sun salutation A, recorded from a
# real person (DEMO_ROUTINE=sun-salutation for the synthetic twelve-pose one).
# Usage: deploy/demo.sh [BUILD_DIR]
#
# Starts emotion-server on var/demo/emotion.db and the therapists' web portal (emotion-web) beside
# it, creates (on the first run) a demo admin, a demo
# therapist and a demo player assigned to the therapist, starts emotion-agent with the simulated
# player (the left arm 12 degrees low in the poses with the arms overhead: within the gate's
# tolerance, so the routine goes on, but the feedback finds it and says so), runs the routine in live mode,
# shows the client in a window when there is a display (else writes screenshots), then prints the
# feedback and writes the therapist's report. At a terminal it then keeps the portal running, so the
# session can be looked at in a browser, until Ctrl-C. Every process it started is stopped at the
# end, also on Ctrl-C. A second run reuses the demo accounts and adds a session, so the progress chart
# grows; `rm -rf var/demo` starts afresh.
#
# Environment: DEMO_SPEED (simulated seconds per real second, default 8; 1 = real time),
# DEMO_WEB (the portal's address, default 127.0.0.1:8080, another free port when that is taken;
# "off": no portal), DEMO_WAIT (1: keep the portal up at the end, 0: do not; default: when
# standard input is a terminal),
# DEMO_DIR (default var/demo), DEMO_CLIENT (window|screenshots|none; default: window when
# $DISPLAY is set, else screenshots).
set -euo pipefail
build=${1:-build}
top=$(cd "$(dirname "$0")/.." && pwd)
case "$build" in /*) ;; *) build="$top/$build" ;; esac
out=${DEMO_DIR:-$top/var/demo}
speed=${DEMO_SPEED:-8}
client_mode=${DEMO_CLIENT:-$([ -n "${DISPLAY:-}" ] && echo window || echo screenshots)}
server_bin="$build/server/emotion-server"
agent_bin="$build/capture-agent/emotion-agent"
client_bin="$build/client/render/emotion-client"
ctl_bin="$build/client/emotionctl/emotionctl"
web_bin="$build/client/web/emotion-web"
web_listen=${DEMO_WEB:-127.0.0.1:8080}
wait_at_end=${DEMO_WAIT:-$([ -t 0 ] && echo 1 || echo 0)}
mkdir -p "$out/secrets"
chmod 0700 "$out/secrets"

pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
}
trap cleanup EXIT
trap 'echo "demo: interrupted" >&2; exit 130' INT TERM

say() { printf '\n== %s\n' "$*"; }

# Demo passwords: random on the first run, kept beside the database (mode 0600).
password_file() {
  local f="$out/secrets/$1.pw"
  [ -s "$f" ] || (umask 077; head -c 18 /dev/urandom | base64 | tr -d '/+=' > "$f")
  echo "$f"
}

# The routine, and the milestones of its arms-overhead poses, where the simulated player's left arm
# stays low.
routine="${DEMO_ROUTINE:-sun-salutation-a}"
case "$routine" in
  sun-salutation-a) overhead="1+10"; overhead_words="raised arms and the chair" ;;
  sun-salutation) overhead="2+11"; overhead_words="poses 2 and 11, the raised arms" ;;
  *) echo "demo: DEMO_ROUTINE is sun-salutation-a or sun-salutation, not '$routine'" >&2; exit 2 ;;
esac

say "The expert: $routine, exported to $out"
"$ctl_bin" routine export "$routine" -o "$out/expert.take"
"$ctl_bin" take export --format csv "$out/expert.take" "$out/expert.csv"
"$ctl_bin" take export --format bvh "$out/expert.take" "$out/expert.bvh"

db="$out/emotion.db"
first_run=0
if [ ! -f "$db" ]; then
  first_run=1
  "$server_bin" --create-admin demo-admin --db "$db" < "$(password_file admin)" >/dev/null
fi

say "Starting emotion-server on $db"
rm -f "$out/port"
"$server_bin" --listen 127.0.0.1:0 --db "$db" --port-file "$out/port" > "$out/server.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 300); do
  [ -s "$out/port" ] && break
  kill -0 "${pids[0]}" 2>/dev/null || { cat "$out/server.log" >&2; exit 1; }
  sleep 0.1
done
[ -s "$out/port" ] || { echo "demo: the server did not start; see $out/server.log" >&2; exit 1; }
server="127.0.0.1:$(cat "$out/port")"
echo "listening on $server"

portal=""
if [ "$web_listen" != off ] && [ -x "$web_bin" ]; then
  say "Starting the web portal (emotion-web)"
  for listen in "$web_listen" "${web_listen%:*}:0"; do
    rm -f "$out/web-port"
    "$web_bin" --server "$server" --listen "$listen" --port-file "$out/web-port" > "$out/web.log" 2>&1 &
    web_pid=$!
    for _ in $(seq 1 100); do
      [ -s "$out/web-port" ] && break
      kill -0 "$web_pid" 2>/dev/null || break
      sleep 0.1
    done
    if [ -s "$out/web-port" ]; then
      pids+=("$web_pid")
      portal_pid=$web_pid
      portal="http://${listen%:*}:$(cat "$out/web-port")/"
      break
    fi
    wait "$web_pid" 2>/dev/null || true
  done
  [ -n "$portal" ] && echo "the portal is at $portal" || echo "(the portal did not start; see $out/web.log)"
fi

ctl() {  # ctl ROLE ARGS...: emotionctl as that demo user
  local who=$1
  shift
  "$ctl_bin" --server "$server" --token-file "$out/secrets/$who.token" "$@"
}
login() { ctl "$1" login --user "demo-$1" --password-file "$(password_file "$1")" >/dev/null; }

login admin
if [ "$first_run" = 1 ]; then
  say "Creating demo-therapist and demo-player (assigned to the therapist)"
  ctl admin account create demo-therapist --role therapist --password-file "$(password_file therapist)"
  ctl admin account create demo-player --role player --password-file "$(password_file player)"
  ctl admin assign demo-therapist demo-player
fi
login therapist
login player

say "demo-player starts a live session"
started=$(ctl player session start "$routine" --mode live)
echo "$started"
session=$(echo "$started" | sed -n 's/^session \([0-9]*\) started.*/\1/p')
[ -n "$session" ] || { echo "demo: could not start a session" >&2; exit 1; }

say "emotion-agent with the simulated player (left arm 12 degrees low in $overhead_words, within the gate's tolerance), ${speed}x"
"$agent_bin" --server "$server" --token-file "$out/secrets/player.token" \
  --source "sim:routine=$routine,fault=shoulder_l.elevation:-12@$overhead,noise=0.3" --spool "$out/agent.spool" --speed "$speed" \
  > "$out/agent.log" 2>&1 &
agent_pid=$!
pids+=("$agent_pid")

if [ "$client_mode" = window ] && [ -x "$client_bin" ]; then
  "$client_bin" --server "$server" --session "$session" --token-file "$out/secrets/player.token" \
    > "$out/client.log" 2>&1 &
  pids+=($!)
fi

say "Following session $session (the expert waits at each milestone for the player)"
deadline=$(( $(date +%s) + 120 + 900 / ${speed%.*} ))
last=""
while :; do
  line=$(ctl player session show "$session" | sed -n '2p')
  if [ "$line" != "$last" ]; then echo "  $line"; last=$line; fi
  case "$line" in *finished*) break ;; esac
  case "$line" in *ended*|*interrupted*) echo "demo: the session stopped early; see $out/*.log" >&2; exit 1 ;; esac
  if [ "$(date +%s)" -gt "$deadline" ]; then echo "demo: timed out; see $out/agent.log" >&2; exit 1; fi
  kill -0 "$agent_pid" 2>/dev/null || { echo "demo: the agent stopped; see $out/agent.log" >&2; exit 1; }
  sleep 1
done

say "Feedback (as the therapist sees it)"
ctl therapist session show "$session"
ctl therapist session show "$session" --json > "$out/feedback.json"
ctl therapist session export "$session" --format take -o "$out/player.take"
ctl therapist session report "$session" -o "$out/report.html"

if [ "$client_mode" = screenshots ] && [ -x "$client_bin" ]; then
  say "Screenshots of the client"
  run_gl=()
  if [ -z "${DISPLAY:-}" ]; then run_gl=(xvfb-run -a -s "-screen 0 1280x720x24"); fi
  for mode in live results; do
    "${run_gl[@]}" "$client_bin" --headless --take "$out/player.take" --mode "$mode" --at 10 \
      --screenshot "$out/client-$mode.png" --mute >> "$out/client.log" 2>&1 \
      && echo "  $out/client-$mode.png" || echo "  (no $mode screenshot; see $out/client.log)"
  done
fi

say "Progress of demo-player"
ctl therapist progress demo-player

cat <<EOT

Done. The therapist's report: $out/report.html
The player's take: $out/player.take (emotion-client --take $out/player.take --mode results)
Logs: $out/server.log, $out/agent.log, $out/web.log
EOT
if [ -n "$portal" ]; then
  cat <<EOT
The therapist's portal: $portal
  sign in as demo-therapist with the password in $out/secrets/therapist.pw
  (demo-player: $out/secrets/player.pw; demo-admin: $out/secrets/admin.pw)
EOT
  if [ "$wait_at_end" = 1 ]; then
    echo "The portal keeps running; press Ctrl-C to stop it."
    trap 'echo; exit 0' INT
    wait "$portal_pid" || true
  fi
fi
