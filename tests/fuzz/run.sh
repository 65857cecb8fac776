#!/usr/bin/env bash
# Runs every libFuzzer target for a bounded time from its seed corpus (tests/fuzz/corpus/<target>),
# as CI does (.ci/run). New inputs go to a scratch copy; the corpus in the repository is not
# changed. A crash fails the run and leaves its input in BUILD_DIR/fuzz-artifacts/. Fuzzers run
# side by side, FUZZ_JOBS at a time (the number of cores unless set).
# Usage: tests/fuzz/run.sh BUILD_DIR [SECONDS_EACH]   (a build with -DEMOTION_FUZZ=ON)
set -euo pipefail
top="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:?usage: run.sh BUILD_DIR [SECONDS_EACH]}"
seconds="${2:-30}"
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT

declare -A where=(
  [take_fuzz]=common/fuzz [routine_fuzz]=common/fuzz [export_fuzz]=common/fuzz [bvh_fuzz]=common/fuzz
  [opensense_fuzz]=common/fuzz [mtmanager_fuzz]=common/fuzz
  [xbus_fuzz]=capture-agent/fuzz [mtb_fuzz]=capture-agent/fuzz [slimevr_fuzz]=capture-agent/fuzz
  [request_fuzz]=server/fuzz
  [web_request_fuzz]=client/web/fuzz [reminder_fuzz]=client/emotionctl/fuzz
)
artifacts="$build/fuzz-artifacts"
mkdir -p "$artifacts"
# Fuzzers are single-threaded: as many run at once as the machine has cores (FUZZ_JOBS).
jobs="${FUZZ_JOBS:-$(nproc)}"

# One fuzzer for its time; its lines go to $scratch/<target>.out, and <target>.ok marks a pass.
fuzz_one() {
  local target=$1 bin="$build/${where[$1]}/$1" log="$scratch/$1.log" out="$scratch/$1.out"
  mkdir -p "$scratch/$target"
  cp -r "$top/tests/fuzz/corpus/$target/." "$scratch/$target/"
  # The request fuzzer keeps one server's services across inputs on purpose: no leak checks.
  local leaks=1
  [ "$target" = request_fuzz ] && leaks=0
  if "$bin" -max_total_time="$seconds" -max_len=16384 -timeout=10 -rss_limit_mb=4096 \
       -detect_leaks=$leaks -print_final_stats=1 -artifact_prefix="$artifacts/$target-" \
       "$scratch/$target" >"$log" 2>&1; then
    local runs
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')
    echo "fuzz: $target: $runs inputs in ${seconds} s, nothing found" >"$out"
    touch "$scratch/$target.ok"
  else
    {
      echo "fuzz: $target FAILED; the end of its log:"
      tail -40 "$log"
      ls "$artifacts/$target-"* 2>/dev/null | sed 's/^/  input: /' || true
    } >"$out"
  fi
}

targets=(take_fuzz routine_fuzz export_fuzz bvh_fuzz opensense_fuzz mtmanager_fuzz xbus_fuzz mtb_fuzz
         slimevr_fuzz request_fuzz web_request_fuzz reminder_fuzz)
for target in "${targets[@]}"; do
  [ -x "$build/${where[$target]}/$target" ] || { echo "fuzz: $build/${where[$target]}/$target is not built" >&2; exit 1; }
done
for target in "${targets[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
  fuzz_one "$target" &
done
wait
failed=0
for target in "${targets[@]}"; do
  if [ -e "$scratch/$target.ok" ]; then
    cat "$scratch/$target.out"
  else
    cat "$scratch/$target.out" >&2
    failed=1
  fi
done
exit $failed
