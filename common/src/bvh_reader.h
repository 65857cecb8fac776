// A reader of BVH text (the hierarchy, then the motion frame by frame) for bvh_import.cpp. It
// knows the file format and its bounds (emotion/bvh_import.h), nothing of our skeleton. Private
// to common/.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/quat.h"
#include "emotion/status.h"

namespace emotion::bvh {

enum class Channel : std::uint8_t {
  kXposition,
  kYposition,
  kZposition,
  kXrotation,
  kYrotation,
  kZrotation
};

inline bool IsRotation(Channel c) { return c >= Channel::kXrotation; }
// 0, 1, 2 for X, Y, Z.
inline int Axis(Channel c) { return static_cast<int>(c) % 3; }

// A ROOT, a JOINT or an End Site, in file order: every parent comes before its children.
struct Node {
  std::string name;  // empty for an End Site
  int parent = -1;   // -1 for the root
  int first_child = -1;
  bool end_site = false;
  std::size_t line = 0;         // where it is declared
  Vec3 offset{0.0};             // in the parent's frame, BVH axes, the file's units
  std::size_t first_value = 0;  // index on a frame line of its first channel's value
  std::size_t channel_count = 0;
  std::array<Channel, 6> channels{};
};

class Reader {
 public:
  Reader(std::string_view text, std::string_view file_name) : text_(text), file_(file_name) {}

  // Reads HIERARCHY ... MOTION, Frames: and Frame Time:.
  Status ReadHeader();
  const std::vector<Node>& nodes() const { return nodes_; }
  std::size_t channel_count() const { return channel_count_; }
  std::size_t frame_count() const { return frame_count_; }
  double frame_time_s() const { return frame_time_s_; }

  // Reads the next frame line into `values` (resized to channel_count()): exactly that many
  // finite numbers, rotations within ±kMaxBvhAngleDeg. Call frame_count() times, then ReadEnd().
  Status ReadFrame(std::vector<double>& values);
  // Only blank lines may follow the last frame.
  Status ReadEnd();

  // "<file>:<line>: <what>".
  Status Error(std::size_t line, const std::string& what) const;

 private:
  struct Token {
    std::string_view text;  // empty at the end of the text
    std::size_t line = 0;
  };

  void PassNewline();
  Token Next();
  Status Expect(std::string_view keyword);
  Status ReadNodeItem(const Token& t);
  Status OpenNode(const Token& keyword, bool end_site);
  Status ReadOffset(Node& node);
  Status ReadChannels(Node& node, const Token& keyword);
  Status ReadMotionHeader();
  Status CheckValue(std::size_t index, std::string_view token, double v, std::size_t line) const;
  std::string ChannelName(std::size_t index) const;
  // The next line that holds more than blanks; false at the end of the text.
  bool NextNonBlankLine(std::string_view& line, std::size_t& line_no);

  std::string_view text_;
  std::string_view file_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
  std::vector<Node> nodes_;
  struct Seen {
    bool offset = false, channels = false;
  };
  std::vector<Seen> seen_;  // per node: which of its once-only lines came
  std::vector<int> open_;   // the nodes whose '}' has not come yet
  std::size_t joint_count_ = 0;
  std::size_t end_site_count_ = 0;
  std::size_t channel_count_ = 0;
  std::vector<bool> rotation_;  // per channel index: a rotation channel
  std::size_t frame_count_ = 0;
  std::size_t frames_read_ = 0;
  double frame_time_s_ = 0;
};

}  // namespace emotion::bvh
