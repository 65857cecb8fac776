#!/usr/bin/env bash
# The main job behind `make demo`. Usage: deploy/demo.sh BUILD_DIR
# Writes the sun salutation expert take under var/demo/, exports it to CSV and BVH, and prints a
# summary. (Later stages grow this into a whole live session with server, agent and client.)
set -euo pipefail
build=${1:-build}
top=$(cd "$(dirname "$0")/.." && pwd)
ctl="$build/client/emotionctl/emotionctl"
out="$top/var/demo"
mkdir -p "$out"

"$ctl" routine export sun-salutation -o "$out/expert.take"
"$ctl" take export --format csv "$out/expert.take" "$out/expert.csv"
"$ctl" take export --format bvh "$out/expert.take" "$out/expert.bvh"

echo
"$ctl" routine show sun-salutation
echo
"$ctl" take info "$out/expert.take"
echo
echo "Wrote $out/expert.take, expert.csv and expert.bvh (open the BVH in Blender: File > Import > Motion Capture)."
