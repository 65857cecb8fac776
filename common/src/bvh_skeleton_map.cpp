// Which BVH joints stand for our segments: the built-in maps and map files (emotion/bvh_import.h).
#include <algorithm>

#include "emotion/bvh_import.h"

namespace emotion {
namespace {

constexpr std::size_t kMaxJointNameBytes = 256;
constexpr std::size_t kMaxAlternatives = 8;

// Per segment, canonical order, the joint names in order of preference, '|' between them.
struct BuiltInMap {
  std::string_view name;
  std::array<std::string_view, kSegmentCount> joints;
};

// Detection tries them in this order (emotion/bvh_import.h). Sources: our own export
// (take_bvh.cpp names joints as segments); Xsens MVN's BVH export; Rokoko Studio's BVH export,
// whose shoulders hang from Spine3, or from Spine2 in files without one; Mixamo's rig, whose
// "mixamorig:" prefix some tools drop; the CMU database as the cgspeed release converted it.
constexpr std::array<BuiltInMap, 5> kBuiltIns = {{
    {"emotion",
     {"pelvis", "chest", "upper_arm_l", "forearm_l", "upper_arm_r", "forearm_r", "thigh_l",
      "shank_l", "thigh_r", "shank_r"}},
    {"mvn",
     {"Pelvis", "T8", "LeftUpperArm", "LeftForeArm", "RightUpperArm", "RightForeArm",
      "LeftUpperLeg", "LeftLowerLeg", "RightUpperLeg", "RightLowerLeg"}},
    {"rokoko",
     {"Hips", "Spine3|Spine2", "LeftArm", "LeftForeArm", "RightArm", "RightForeArm", "LeftUpLeg",
      "LeftLeg", "RightUpLeg", "RightLeg"}},
    {"mixamo",
     {"mixamorig:Hips|Hips", "mixamorig:Spine2|Spine2", "mixamorig:LeftArm|LeftArm",
      "mixamorig:LeftForeArm|LeftForeArm", "mixamorig:RightArm|RightArm",
      "mixamorig:RightForeArm|RightForeArm", "mixamorig:LeftUpLeg|LeftUpLeg",
      "mixamorig:LeftLeg|LeftLeg", "mixamorig:RightUpLeg|RightUpLeg",
      "mixamorig:RightLeg|RightLeg"}},
    {"cmu",
     {"Hips", "Spine1", "LeftArm", "LeftForeArm", "RightArm", "RightForeArm", "LeftUpLeg",
      "LeftLeg", "RightUpLeg", "RightLeg"}},
}};

std::vector<std::string> SplitAlternatives(std::string_view names) {
  std::vector<std::string> out;
  for (std::size_t start = 0; start <= names.size();) {
    const std::size_t bar = std::min(names.find('|', start), names.size());
    out.emplace_back(names.substr(start, bar - start));
    start = bar + 1;
  }
  return out;
}

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r'; }

std::vector<std::string_view> Words(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (true) {
    while (i < line.size() && IsSpace(line[i])) ++i;
    if (i == line.size()) return words;
    const std::size_t start = i;
    while (i < line.size() && !IsSpace(line[i])) ++i;
    words.push_back(line.substr(start, i - start));
  }
}

std::string SegmentList() {
  std::string out;
  for (Segment s : kAllSegments) out += (out.empty() ? "" : ", ") + std::string(SegmentName(s));
  return out;
}

// One line of a map file, its comment removed; `given[s]` is the line that named segment s.
Status ReadMapLine(std::string_view line, std::size_t line_no, std::string_view file,
                   BvhSkeletonMap& map, std::array<std::size_t, kSegmentCount>& given) {
  const auto words = Words(line);
  if (words.empty()) return Status::Ok();
  auto error = [&](const std::string& what) {
    return Status::InvalidArgument(std::string(file) + ":" + std::to_string(line_no) + ": " + what);
  };
  const auto segment = SegmentFromName(words[0]);
  if (!segment) {
    return error("unknown segment '" + std::string(words[0].substr(0, 40)) +
                 "' (segments: " + SegmentList() + ")");
  }
  const std::string name(SegmentName(*segment));
  if (given[Index(*segment)] != 0) {
    return error("segment " + name + " again (first on line " +
                 std::to_string(given[Index(*segment)]) + ")");
  }
  if (words.size() < 2) return error("segment " + name + " wants the name of its BVH joint");
  if (words.size() > 1 + kMaxAlternatives) {
    return error("segment " + name + " names more than " + std::to_string(kMaxAlternatives) +
                 " joints");
  }
  for (std::size_t i = 1; i < words.size(); ++i) {
    if (words[i].size() > kMaxJointNameBytes) return error("a joint name over 256 bytes");
    map.joints[Index(*segment)].emplace_back(words[i]);
  }
  given[Index(*segment)] = line_no;
  return Status::Ok();
}

}  // namespace

std::vector<std::string_view> BuiltInBvhSkeletonNames() {
  std::vector<std::string_view> names;
  names.reserve(std::size(kBuiltIns));
  for (const BuiltInMap& m : kBuiltIns) names.push_back(m.name);
  return names;
}

Result<BvhSkeletonMap> BuiltInBvhSkeleton(std::string_view name) {
  for (const BuiltInMap& m : kBuiltIns) {
    if (m.name != name) continue;
    BvhSkeletonMap map;
    map.name = std::string(m.name);
    for (Segment s : kAllSegments) map.joints[Index(s)] = SplitAlternatives(m.joints[Index(s)]);
    return map;
  }
  std::string known;
  for (const BuiltInMap& m : kBuiltIns) known += (known.empty() ? "" : ", ") + std::string(m.name);
  return Status::NotFound("no built-in skeleton '" + std::string(name.substr(0, 40)) +
                          "' (there is: " + known + ")");
}

Result<BvhSkeletonMap> ParseBvhSkeletonMap(std::string_view text, std::string_view file_name) {
  if (text.size() > kMaxBvhSkeletonMapBytes) {
    return Status::InvalidArgument(std::string(file_name) +
                                   ": over 64 KiB; a map file has ten lines");
  }
  BvhSkeletonMap map;
  map.name = std::string(file_name);
  std::array<std::size_t, kSegmentCount> given{};
  std::size_t line_no = 0;
  for (std::size_t pos = 0; pos <= text.size();) {
    const std::size_t nl = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    line = line.substr(0, line.find('#'));
    if (auto s = ReadMapLine(line, line_no, file_name, map, given); !s.ok()) return s;
  }
  std::string missing;
  for (Segment s : kAllSegments) {
    if (given[Index(s)] == 0) {
      missing += (missing.empty() ? "" : ", ") + std::string(SegmentName(s));
    }
  }
  if (!missing.empty()) {
    return Status::InvalidArgument(std::string(file_name) + ": no line for " + missing +
                                   " (each segment wants a line 'segment JointName')");
  }
  return map;
}

}  // namespace emotion
