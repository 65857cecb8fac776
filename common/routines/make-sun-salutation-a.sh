#!/usr/bin/env bash
# Makes sun-salutation-a.take, the recorded expert take of the built-in sun-salutation-a, from the
# CMU recording the repository keeps (tests/data/cmu-144_30/; docs/coach.md, "A real person"):
# import at 100 Hz, a full reset of the trunk and legs where the subject stands at the start,
# round 1 cut out with its milestones at the holds. tests/common/real_motion_test.cpp checks that
# the shipped take has these frames. Usage: common/routines/make-sun-salutation-a.sh [EMOTIONCTL]
set -euo pipefail
top="$(cd "$(dirname "$0")/../.." && pwd)"
ctl="${1:-$top/build/client/emotionctl/emotionctl}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
gzip -dc "$top/tests/data/cmu-144_30/144_30.bvh.gz" > "$work/144_30.bvh"
(cd "$work" && "$ctl" take import --format bvh 144_30.bvh whole.take --skeleton cmu --rate 100 \
   --standing 0.2:0.6 --routine sun-salutation-a --player expert >/dev/null)
"$ctl" take cut "$work/whole.take" "$top/common/routines/sun-salutation-a.take" --from 4.0 --to 25.2 \
  --milestones 5.5,7.9,8.95,11.0,12.0,13.6,15.9,19.2,20.25,22.5,24.7
