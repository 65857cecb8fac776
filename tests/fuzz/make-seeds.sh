#!/usr/bin/env bash
# Writes the fuzzers' seed corpora (docs/development.md): a few valid
# inputs per target, from which libFuzzer mutates. The corpora are in the repository; run this
# only to make them again, after a wire or file format changed.
# Usage: tests/fuzz/make-seeds.sh BUILD_DIR   (a build with emotionctl, for the take file)
set -euo pipefail
top="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:?usage: make-seeds.sh BUILD_DIR}"
ctl="$build/client/emotionctl/emotionctl"
out="$top/tests/fuzz/corpus"
# Only the folders written here: web_request_fuzz's and reminder_fuzz's seeds are written by hand.
for d in take_fuzz export_fuzz routine_fuzz bvh_fuzz opensense_fuzz mtmanager_fuzz xbus_fuzz mtb_fuzz slimevr_fuzz request_fuzz; do
  rm -rf "${out:?}/$d"
  mkdir -p "$out/$d"
done
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# Bytes from hex: hex "FA FF 00 00 01" > file
hex() { printf '%s' "$*" | tr -d ' \n' | xxd -r -p; }
# An Xbus message with its checksum: xbus BID MID DATAHEX...
xbus() {
  local bid=$1 mid=$2; shift 2
  local data; data=$(printf '%s' "$*" | tr -d ' ')
  local len=$(( ${#data} / 2 ))
  local sum=$(( 0x$bid + 0x$mid + len ))
  for ((i = 0; i < ${#data}; i += 2)); do sum=$(( sum + 0x${data:i:2} )); done
  printf 'FA%s%s%02X%s%02X' "$bid" "$mid" "$len" "$data" $(( (256 - sum % 256) % 256 ))
}

# --- takes: a CSV of six frames, the same as a take file
{
  header="time_s,milestone"
  for s in pelvis chest upper_arm_l forearm_l upper_arm_r forearm_r thigh_l shank_l thigh_r shank_r; do
    header+=",${s}_qw,${s}_qx,${s}_qy,${s}_qz"
  done
  echo "$header"
  for i in 0 1 2 3 4 5; do
    row="0.0$i,$(( i == 3 ? 1 : 0 ))"
    for s in 1 2 3 4 5 6 7 8 9 10; do row+=",0.7071067811865476,0.7071067811865476,0,0"; done
    echo "$row"
  done
} > "$tmp/six.csv"
cp "$tmp/six.csv" "$out/export_fuzz/six-frames.csv"
head -2 "$tmp/six.csv" > "$out/export_fuzz/one-frame.csv"
"$ctl" take import --format csv "$tmp/six.csv" "$out/take_fuzz/six-frames.take" --routine fuzz
cp "$tmp/six.csv" "$out/take_fuzz/six-frames.csv"
# The same frames in a version 3 take (docs/take-format.md): milestone 1 skipped, with its gate
# record (waited 40.5 s, hold 1 s, tolerance 25 degrees). The header's CRC-32 is gzip's, the same
# IEEE one, in the first four of the eight bytes that end a gzip stream (little-endian, as here).
v1_take="$out/take_fuzz/six-frames.take"
v1_header=20  # the v1 header's length: its four strings, each a u16 length and the bytes, and the CRC
for _ in 1 2 3 4; do
  v1_header=$(( v1_header + 2 + $(od --endian=little -An -tu2 -j "$v1_header" -N2 "$v1_take") ))
done
v1_header=$(( v1_header + 4 ))
hex 454D4F54414B450A 0300 0A00 0000000000005940 \
  0400 "$(printf fuzz | xxd -p)" 0000 1400 "$(printf 2026-12-20T10:00:00Z | xxd -p)" 0400 "$(printf live | xxd -p)" \
  0100 0100 \
  0100 0100 0000000000404440 000000000000F03F 0000000000003940 01 > "$tmp/v3-header"
{ cat "$tmp/v3-header"; gzip -c < "$tmp/v3-header" | tail -c 8 | head -c 4; tail -c +$(( v1_header + 1 )) "$v1_take"; } \
  > "$out/take_fuzz/six-frames-v3.take"
# A version 4 take: a knee patient's five sensors, the other segments' CSV cells empty.
{ head -1 "$tmp/six.csv"
  tail -n +2 "$tmp/six.csv" | awk -F, -v OFS=, '{ for (s = 1; s <= 5; ++s) for (c = 0; c < 4; ++c) $(3 + 4 * s + c) = ""; print }'
} > "$tmp/knee.csv"
"$ctl" take import --format csv "$tmp/knee.csv" "$out/take_fuzz/knee-v4.take" --routine fuzz

# --- BVH to import: our own export of the six frames, cut short too; the CMU recording's
# hierarchy and first frames (tests/data/cmu-144_30/README.md for its source and credit); a
# hand-written file with other channel orders, positions among the rotations, a joint without
# channels and one without an End Site; a skeleton map file. Each well under -max_len=16384.
"$ctl" take export --format bvh "$out/take_fuzz/six-frames.take" "$out/bvh_fuzz/six-frames.bvh"
head -c 1500 "$out/bvh_fuzz/six-frames.bvh" > "$out/bvh_fuzz/cut-short.bvh"
# (sed reads to the end: head would close the pipe early, and pipefail fail the script.)
gzip -dc "$top/tests/data/cmu-144_30/144_30.bvh.gz" | tr -d '\r' \
  | sed -n '1,200{s/^Frames: .*/Frames: 13/;p}' > "$out/bvh_fuzz/cmu-144_30-start.bvh"
cat > "$out/bvh_fuzz/orders.bvh" <<'BVH'
HIERARCHY
ROOT Hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xrotation Xposition Yrotation Yposition Zrotation Zposition
  JOINT Spine1
  {
    OFFSET 0 20 1
    CHANNELS 3 Yrotation Xrotation Zrotation
    JOINT LeftArm
    {
      OFFSET 15 10 0
      CHANNELS 3 Xrotation Yrotation Zrotation
      JOINT LeftForeArm
      {
        OFFSET 28 0 0
        CHANNELS 2 Zrotation Yrotation
        End Site
        {
          OFFSET 25 0 0
        }
      }
    }
    JOINT RightShoulder
    {
      OFFSET 0 0 0
      CHANNELS 0
      JOINT RightArm
      {
        OFFSET -15 10 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT RightForeArm
        {
          OFFSET -28 0 0
          CHANNELS 1 Yrotation
        }
      }
    }
  }
  JOINT LeftUpLeg
  {
    OFFSET 9 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT LeftLeg
    {
      OFFSET 2 -42 0
      CHANNELS 3 Xrotation Zrotation Yrotation
      End Site
      {
        OFFSET 2 -42 0
      }
    }
  }
  JOINT RightUpLeg
  {
    OFFSET -9 0 0
    CHANNELS 3 Yrotation Zrotation Xrotation
    JOINT RightLeg
    {
      OFFSET -2 -42 0
      CHANNELS 3 Zrotation Yrotation Xrotation
      End Site
      {
        OFFSET -2 -42 0
      }
    }
  }
}
MOTION
Frames: 4
Frame Time: .0333333
0 0 0 90 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
1.5 0.1 -2.25 90.5 3 0.2 1 2 3 -40 10 5 30 -5 20 15 -10 80 -10 5 2 25 -3 1 12 6 -4 30 2 -1
3 0.2 -4.5 91 6 0.4 2 4 6 -45 12 6 60 -6 25 20 -12 100 -12 6 3 40 -4 2 15 8 -5 45 3 -2
4.5 0.3 -6.75 91.5 9 0.6 3 6 9 -50 14 7 90 -7 30 25 -14 120 -14 7 4 55 -5 3 18 10 -6 60 4 -3
BVH
cat > "$out/bvh_fuzz/cmu.map" <<'MAP'
# segment  BVH joint (the first of several the file has)
pelvis      Hips
chest       Spine2 Spine1
upper_arm_l LeftArm
forearm_l   LeftForeArm
upper_arm_r RightArm
forearm_r   RightForeArm
thigh_l     LeftUpLeg
shank_l     LeftLeg
thigh_r     RightUpLeg
shank_r     RightLeg
MAP

# --- OpenSense orientations to import (docs/take-format.md, "OpenSense out (and in)"): our export of
# the six frames; a researcher's file with a name line, CRLF line endings, a forearm named by its
# ulna, a foot we have no segment for and no DataRate; a file with only some segments worn.
"$ctl" take export --format opensense "$out/take_fuzz/six-frames.take" "$out/opensense_fuzz/six-frames.sto"
printf '%s\r\n' walking_orientations DataType=Quaternion version=3 OpenSimVersion=4.1 endheader \
  "$(printf 'time\tpelvis_imu\tcalcn_r_imu\tfemur_r_imu\tulna_l_imu')" \
  "$(printf '0.5\t0.7071067811865476,0.7071067811865476,0,0\t1,0,0,0\t0.9659258262890683,0,0.25881904510252074,0\t1,0,0,0')" \
  "$(printf '0.52\t0.7071067811865476,0.7071067811865476,0,0\t\t0.9659258262890683,0,0.25881904510252074,0\t1.0004,0,0,0')" \
  > "$out/opensense_fuzz/researcher.sto"
printf 'DataRate=60.000000\nDataType=Quaternion\nversion=3\nOpenSimVersion=4.5\nendheader\n%s\n%s\n%s\n' \
  "$(printf 'time\tpelvis_imu\ttorso_imu\tfemur_l_imu\ttibia_l_imu')" \
  "$(printf '0\t1,0,0,0\t0.9238795325112867,0,0.3826834323650898,0\t1,0,0,0\t-1,0,0,0')" \
  "$(printf '0.016666666666666666\t1,0,0,0\t0.9238795325112867,0,0.3826834323650898,0\t1,0,0,0\t-1,0,0,0')" \
  > "$out/opensense_fuzz/legs.sto"

# --- MT Manager exports to import (docs/take-format.md, "MT Manager in"): the input is a map, a
# form feed, the pelvis's export, a form feed, the chest's. The first 40 rows of two real exports
# (tests/data/opensense-mtw/README.md for their source and credit) with our map and with
# OpenSim's; exports with quaternion and Euler columns whose packet counter wraps and skips.
tar -C "$tmp" -xJf "$top/tests/data/opensense-mtw/opensense-mtw.tar.xz"
mtw="$tmp/opensense-mtw/MT_012005D6_009-001_"
{ printf '00B42279 pelvis\n00B42268 chest\n\f'; sed -n '1,46p' "${mtw}00B42279.txt"; printf '\f'
  sed -n '1,46p' "${mtw}00B42268.txt"; } > "$out/mtmanager_fuzz/real-rows.txt"
{ cat "$tmp/opensense-mtw/myIMUMappings.xml"; printf '\f'; sed -n '1,20p' "${mtw}00B42279.txt"; printf '\f'
  sed -n '1,20p' "${mtw}00B42268.txt"; } > "$out/mtmanager_fuzz/opensim-map.txt"
{ printf '00B42279 pelvis\n\f// Update Rate: 50Hz\nPacketCounter\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\n'
  printf '65534\t1\t0\t0\t0\n65535\t0.9998\t0.02\t0\t0\n00001\t0.9992\t0.04\t0\t0\n00002\t\t\t\t\n'; } \
  > "$out/mtmanager_fuzz/quaternion-wrap.txt"
{ printf '\f// Update Rate: 100.0Hz\n// Filter Profile: human (46.1)\nPacketCounter\tRoll\tPitch\tYaw\n'
  printf '10\t0\t0\t90\n11\t1\t-2\t91\n14\t2\t-4\t92\n\f// Update Rate: 100.0Hz\nPacketCounter\tRoll\tPitch\tYaw\n'
  printf '09\t0\t30\t90\n10\t0\t31\t90\n11\t0\t32\t90\n12\t0\t33\t90\n'; } > "$out/mtmanager_fuzz/euler-gap.txt"

# --- routines
cp "$top/common/routines/sun-salutation.routine" "$out/routine_fuzz/"

# --- Xbus: commands from docs, a DeviceID, an MTData2 quaternion frame, a BusData of two MTx
hex FA FF 00 00 01 > "$out/xbus_fuzz/reqdid"
hex "$(xbus FF 01 00300F10)" > "$out/xbus_fuzz/deviceid"
unit="3F800000 00000000 00000000 00000000"   # float32 quaternion (1, 0, 0, 0)
hex "$(xbus FF 36 1020 02 DFC5 2010 10 $unit E020 04 00000081)" > "$out/xbus_fuzz/mtdata2"
hex "$(xbus FF 32 0001 $unit 3F3504F3 3F3504F3 00000000 00000000)" > "$out/xbus_fuzz/busdata"
# Two messages with garbage between: the reader must resynchronise.
{ hex "$(xbus FF 3F)"; hex 00 FA 13 37; hex "$(xbus FF 11)"; } > "$out/xbus_fuzz/resync"

# --- .mtb logs: an Xbus Master's two MTx (Configuration, BusData across the counter's wrap), an
# MTi's MTData2 with its output configuration, and two MTw's Awinda snapshots
zeros() { printf '%0*d' $(( $1 * 2 )) 0; }
config() {  # config MASTER DEVICE...: 100 Hz, orientation output, no sample counter
  local master=$1; shift
  printf '%s 0480 0000 0000 0000 00000000 %s %s %04X' "$master" "$(zeros 16)" "$(zeros 64)" $#
  for id in "$@"; do printf ' %s 0010 0004 00000000 %s' "$id" "$(zeros 8)"; done
}
{ hex "$(xbus FF 0D "$(config 00112233 00500A01 00500A02)")"
  for c in FFFE FFFF 0000 0002; do hex "$(xbus FF 32 $c $unit 3F3504F3 3F3504F3 00000000 00000000)"; done
} > "$out/mtb_fuzz/xbus-master"
{ hex "$(xbus FF 0D "$(config 03601234 03601234)")"; hex "$(xbus FF C1 1020 0190 2010 0190)"
  for c in 000A 000B 000B 000C; do hex "$(xbus FF 36 1020 02 $c 2010 10 $unit)"; done
} > "$out/mtb_fuzz/mti-mtdata2"
{ hex "$(xbus FF 0D "$(config 012102F3 00B4AAA1 00B4AAA2)")"
  for f in 00000001 00000002; do
    hex "$(xbus 01 36 C810 2E 00B4AAA1 $f "$(zeros 38)" E040 01 00)"
    hex "$(xbus 02 36 C811 2E 00B4AAA2 $f "$(zeros 38)" E040 01 00)"
  done
} > "$out/mtb_fuzz/awinda"

# --- SlimeVR: a handshake, a rotation, a bundle, a battery report
{ hex 00000003 0000000000000000 00000004 00000005 00000001 00000000 00000000 00000000 00000016
  hex 05; printf '0.7.1'; hex 0A0B0C0D0E0F; } > "$out/slimevr_fuzz/handshake"
hex 00000011 0000000000000001 00 01 00000000 00000000 00000000 3F800000 03 \
  > "$out/slimevr_fuzz/rotation"
hex 00000064 0000000000000002 000F 00000011 01 01 3F800000 00000000 00000000 00000000 02 \
  > "$out/slimevr_fuzz/bundle"
hex 0000000C 0000000000000003 40800000 3F400000 > "$out/slimevr_fuzz/battery"

# --- requests: caller byte (0 admin, 1 therapist, 2 player, 3 none), method byte, the message
request() {  # request NAME CALLER METHOD TYPE TEXT
  local name=$1 caller=$2 method=$3 type=$4 text=$5
  { printf "\\x$(printf %02x "$caller")\\x$(printf %02x "$method")"
    printf '%s' "$text" | protoc --encode="emotion.v1.$type" -I"$top/proto" \
      emotion/v1/accounts.proto emotion/v1/routines.proto emotion/v1/sessions.proto \
      emotion/v1/history.proto emotion/v1/status.proto emotion/v1/programme.proto; } \
    > "$out/request_fuzz/$name"
}
request register 0 0 RegisterRequest 'name: "newpat" password: "a long password" role: ROLE_PLAYER'
request login 3 1 LoginRequest 'name: "pat" password: "fuzzing password"'
request whoami 2 2 WhoAmIRequest ''
request list-accounts 1 3 ListAccountsRequest 'role: ROLE_PLAYER'
request assign 0 4 AssignPatientRequest 'therapist_id: 2 patient_id: 1'
request list-routines 2 6 ListRoutinesRequest ''
request get-routine 2 7 GetRoutineRequest 'id: "sun-salutation"'
request upload 0 8 UploadRoutineRequest \
  "routine_file: \"$(sed 's/\\/\\\\/g; s/"/\\"/g' "$top/common/routines/sun-salutation.routine" \
    | sed "s/^routine .*/routine fuzz-routine/" | awk '{printf "%s\\n", $0}')\""
request assign-routine 1 9 AssignRoutineRequest 'patient_id: 1 routine_id: "sun-salutation"'
request start-live 2 10 StartSessionRequest 'routine_id: "sun-salutation" mode: SESSION_MODE_LIVE'
request start-replay 1 10 StartSessionRequest \
  'routine_id: "sun-salutation" mode: SESSION_MODE_PLAYER_PLAYBACK patient_id: 1 source_session_id: 1'
request current 2 11 GetCurrentSessionRequest ''
request end 2 12 EndSessionRequest 'session_id: 1'
request calibrate 1 13 CalibrationRequest 'session_id: 1 kind: CALIBRATION_KIND_FULL_RESET countdown_s: 3'
request sessions 1 14 ListSessionsRequest 'patient_id: 1'
request session 2 15 GetSessionRequest 'session_id: 1'
request take 2 16 GetTakeRequest 'session_id: 1 max_frames: 10'
request feedback 1 17 GetSessionRequest 'session_id: 1'
request export 2 18 ExportTakeRequest 'session_id: 1 format: "csv"'
request progress 1 19 GetProgressRequest 'patient_id: 1'
quats=""
for s in 1 2 3 4 5 6 7 8 9 10; do quats+=" segments { w: 1 }"; done
request frame 2 20 IngestMessage "frame { sequence: 1 sensor_time_s: 0.01 $quats }"
request refusal 3 21 RpcStatus \
  'code: 3 message: "frame 6: refused" details { [type.googleapis.com/emotion.v1.FrameRefused] { sequence: 6 } }'
request prescribe 1 22 PrescribeRequest \
  'patient_id: 1 prescription { routines { routine_id: "sun-salutation" tolerance_deg: 20 hold_s: 1
   progression { enabled: true } } times_per_week: 3 from: "2027-01-04" until: "2027-03-28"
   time_zone: "Europe/Amsterdam" note: "gently" }'
request programme 2 23 GetProgrammeRequest ''
request prescriptions 1 24 ListPrescriptionsRequest 'patient_id: 1'
request rate 2 25 RateSessionRequest 'session_id: 1 exertion: 4 pain: 1'
request overviews 1 26 ListPatientOverviewsRequest 'patient_ids: 1 patient_ids: 2 since_unix: 1800000000'
echo "make-seeds: wrote $(find "$out" -type f | wc -l) seeds under $out"
