// Xsens MT Manager's .mtb logs (docs/capture-agent.md, "MT Manager's .mtb logs"): the Xbus
// messages as MT Manager received them, one after another, each with its checksum. Read from
// them: the Configuration (the MTs in bus order and their legacy output), the MTData2 output
// configuration (its rates), and the orientations in legacy MTData (an Xbus Master's BusData, a
// single MT's block) and in MTData2 quaternions. Awinda snapshots (MTw on an Awinda station) are
// found and counted by frame, not made into orientations: what their orientation increments mean
// is not settled (docs/capture-agent.md, "Xsens MTw and the Awinda station"). Pure bytes: the
// callers read the file with ReadFileAtMost (emotion/file_read.h) and kMaxMtbBytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "capture-agent/sources/xsens/xbus.h"
#include "emotion/mtmanager_import.h"
#include "emotion/status.h"

namespace emotion::agent::xbus {

// The largest log read: 512 MiB, ten MTx at 100 Hz for about nine hours.
inline constexpr std::size_t kMaxMtbBytes = std::size_t{512} << 20;

// One MTw's Awinda snapshots: the frame numbers they carry (u32, as sent), how many arrived,
// how many were retransmissions (0xC811) and how many repeated a frame already seen.
struct MtbSnapshots {
  std::string device_id;  // 8 hex digits, from the snapshots themselves
  std::uint32_t bus_id = 0;
  std::uint32_t first_frame = 0, last_frame = 0;
  std::size_t frames = 0;           // distinct frame numbers
  std::size_t retransmissions = 0;  // of them, frames that came as 0xC811
  std::size_t repeats = 0;          // snapshots of a frame already seen, not counted twice
  std::size_t missing = 0;          // frame numbers between the first and last that never came
};

struct MtbLog {
  std::string master_id;  // the Configuration's own device id, 8 hex digits
  double rate_hz = 0;     // samples a second of the orientation output
  // One a MT that sent orientations, in bus order. counter: its packet counter (MTData2), the
  // master's counter (BusData) or the sample counter (a single legacy MT), unwrapped and
  // increasing; without any counter, the sample's place in the log.
  std::vector<MtExport> devices;
  std::vector<std::uint32_t> bus_ids;   // devices[i]'s bus id (kMasterBid: a single device)
  std::vector<MtbSnapshots> snapshots;  // MTw that sent Awinda snapshots, in bus order
  std::size_t messages = 0;             // checksum-valid messages
  std::size_t out_of_order = 0;      // samples whose counter was not after the one before, left out
  std::size_t bad_orientations = 0;  // samples whose quaternion was not unit (1 +- 0.01), left out
  std::uint64_t skipped_bytes = 0;   // bytes between messages that were not one
  std::uint64_t bad_checksums = 0;
};

// Reads a log. Errors name the file and the message (its number among the valid ones, from 1):
// "walk.mtb: message 812 (MTData2 from bus id 3): MTData2 quaternion item has 12 bytes". Fails
// when the log has no Configuration before its first data, when a data message does not fit the
// configured output, when no rate can be found, and when it holds no orientation at all (with
// what it does hold: Awinda snapshots are named with their MTw).
Result<MtbLog> ParseMtb(std::span<const std::uint8_t> bytes, std::string_view file_name);

// "9 MTw sent Awinda snapshots: 00B4123A (bus id 1) frames 0..1941, 2 missing, 2 retransmitted;
// ...": for the import's message and the agent's notice.
std::string DescribeSnapshots(const std::vector<MtbSnapshots>& snapshots);

}  // namespace emotion::agent::xbus
