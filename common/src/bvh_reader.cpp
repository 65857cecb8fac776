// BVH text reader (docs/take-format.md, "BVH in"). The file is untrusted: every count is bounded
// before it is used, and every error names the line.
#include "bvh_reader.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>

#include "emotion/bvh_import.h"

namespace emotion::bvh {
namespace {

constexpr std::size_t kQuoteAtMost = 40;  // bytes of an offending token quoted in a message
constexpr std::size_t kMaxNameBytes = 256;

constexpr std::array<std::string_view, 6> kChannelNames = {"Xposition", "Yposition", "Zposition",
                                                           "Xrotation", "Yrotation", "Zrotation"};

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

bool SameWord(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

// The token as it may be shown: cut short, control bytes replaced.
std::string Quoted(std::string_view text) {
  std::string out = "'";
  for (char c : text.substr(0, kQuoteAtMost)) {
    out += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? '?' : c;
  }
  return out + (text.size() > kQuoteAtMost ? "...'" : "'");
}

// A whole token as a number: from_chars's form (as strtod's), also with a leading '+'.
bool ParseNumber(std::string_view token, double& v) {
  if (token.size() > 1 && token.front() == '+' && token[1] != '-') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  const auto r = std::from_chars(token.data(), end, v);
  return r.ec == std::errc() && r.ptr == end;
}

bool ParseCount(std::string_view token, std::size_t& n) {
  const char* end = token.data() + token.size();
  const auto r = std::from_chars(token.data(), end, n);
  return r.ec == std::errc() && r.ptr == end;
}

std::string Describe(const Node& n) {
  return n.end_site ? "the End Site on line " + std::to_string(n.line)
                    : "joint " + Quoted(n.name) + " (line " + std::to_string(n.line) + ")";
}

}  // namespace

Status Reader::Error(std::size_t line, const std::string& what) const {
  return Status::InvalidArgument(std::string(file_) + ":" + std::to_string(line) + ": " + what);
}

// Lines count from 1; a newline that ends the text starts no line of its own, so the end of the
// text is on the last line.
void Reader::PassNewline() {
  ++pos_;
  if (pos_ < text_.size()) ++line_;
}

Reader::Token Reader::Next() {
  while (pos_ < text_.size() && (IsBlank(text_[pos_]) || text_[pos_] == '\n')) {
    if (text_[pos_] == '\n') {
      PassNewline();
    } else {
      ++pos_;
    }
  }
  const std::size_t start = pos_;
  while (pos_ < text_.size() && !IsBlank(text_[pos_]) && text_[pos_] != '\n') ++pos_;
  return {text_.substr(start, pos_ - start), line_};
}

Status Reader::Expect(std::string_view keyword) {
  const Token t = Next();
  if (SameWord(t.text, keyword)) return Status::Ok();
  return Error(t.line, "expected " + std::string(keyword) + ", found " +
                           (t.text.empty() ? std::string("the end of the file") : Quoted(t.text)));
}

Status Reader::ReadHeader() {
  if (auto s = Expect("HIERARCHY"); !s.ok()) return s;
  const Token root = Next();
  if (!SameWord(root.text, "ROOT")) {
    return Error(root.line, "expected ROOT, found " + Quoted(root.text));
  }
  if (auto s = OpenNode(root, false); !s.ok()) return s;
  while (!open_.empty()) {
    if (auto s = ReadNodeItem(Next()); !s.ok()) return s;
  }
  return ReadMotionHeader();
}

Status Reader::ReadNodeItem(const Token& t) {
  const auto index = static_cast<std::size_t>(open_.back());
  Node& node = nodes_[index];  // only until OpenNode adds a node
  if (t.text.empty()) {
    return Error(t.line, "the file ends inside " + Describe(node) + ": a '}' is missing");
  }
  if (SameWord(t.text, "OFFSET")) return ReadOffset(node);
  if (SameWord(t.text, "CHANNELS")) return ReadChannels(node, t);
  if (SameWord(t.text, "JOINT") || SameWord(t.text, "End")) {
    if (node.end_site) return Error(t.line, "an End Site holds nothing but its OFFSET");
    return OpenNode(t, SameWord(t.text, "End"));
  }
  if (t.text == "}") {
    if (!seen_[index].offset) {
      return Error(t.line, Describe(node) + " closes without an OFFSET");
    }
    open_.pop_back();
    return Status::Ok();
  }
  if (SameWord(t.text, "ROOT")) return Error(t.line, "a ROOT inside " + Describe(node));
  return Error(t.line, "unexpected " + Quoted(t.text) + " in " + Describe(node) +
                           " (expected OFFSET, CHANNELS, JOINT, End Site or })");
}

Status Reader::OpenNode(const Token& keyword, bool end_site) {
  Node node;
  node.end_site = end_site;
  node.line = keyword.line;
  node.parent = open_.empty() ? -1 : open_.back();
  const Token name = Next();
  if (end_site) {
    if (!SameWord(name.text, "Site")) return Error(name.line, "'End' wants 'Site' after it");
    if (++end_site_count_ > kMaxBvhJoints) {
      return Error(keyword.line, "more than " + std::to_string(kMaxBvhJoints) + " End Sites");
    }
  } else {
    const std::string kind(keyword.text);
    if (name.text.empty() || name.text == "{" || name.text == "}") {
      return Error(keyword.line, kind + " wants a joint name");
    }
    if (name.text.size() > kMaxNameBytes) {
      return Error(name.line, "a joint name of " + std::to_string(name.text.size()) +
                                  " bytes; at most " + std::to_string(kMaxNameBytes));
    }
    for (const Node& other : nodes_) {
      if (other.name == name.text) {
        return Error(name.line, "a second joint named " + Quoted(name.text) +
                                    " (the first is on line " + std::to_string(other.line) + ")");
      }
    }
    if (++joint_count_ > kMaxBvhJoints) {
      return Error(keyword.line, "more than " + std::to_string(kMaxBvhJoints) + " joints");
    }
    node.name = std::string(name.text);
  }
  if (open_.size() >= kMaxBvhDepth) {
    return Error(keyword.line, "joints nested deeper than " + std::to_string(kMaxBvhDepth));
  }
  if (auto s = Expect("{"); !s.ok()) return s;
  const int index = static_cast<int>(nodes_.size());
  if (node.parent >= 0 && nodes_[static_cast<std::size_t>(node.parent)].first_child < 0) {
    nodes_[static_cast<std::size_t>(node.parent)].first_child = index;
  }
  node.first_value = channel_count_;
  nodes_.push_back(std::move(node));
  seen_.emplace_back();
  open_.push_back(index);
  return Status::Ok();
}

Status Reader::ReadOffset(Node& node) {
  Seen& seen = seen_[static_cast<std::size_t>(open_.back())];
  if (seen.offset) return Error(line_, "a second OFFSET in " + Describe(node));
  seen.offset = true;
  for (int axis = 0; axis < 3; ++axis) {
    const Token t = Next();
    double v = 0;
    if (!ParseNumber(t.text, v) || !std::isfinite(v)) {
      return Error(t.line, "OFFSET wants three numbers; " + (t.text.empty()
                                                                 ? std::string("the file ends")
                                                                 : Quoted(t.text) + " is not one"));
    }
    if (std::abs(v) > kMaxBvhOffset) {
      return Error(t.line, "OFFSET value " + Quoted(t.text) + " is beyond +-1000000");
    }
    node.offset[axis] = v;
  }
  return Status::Ok();
}

Status Reader::ReadChannels(Node& node, const Token& keyword) {
  Seen& seen = seen_[static_cast<std::size_t>(open_.back())];
  if (node.end_site) return Error(keyword.line, "an End Site has no CHANNELS");
  if (seen.channels) return Error(keyword.line, "a second CHANNELS line in " + Describe(node));
  seen.channels = true;
  const Token count = Next();
  std::size_t n = 0;
  if (!ParseCount(count.text, n) || n > 6) {
    return Error(count.line, "CHANNELS wants a count from 0 to 6, not " + Quoted(count.text));
  }
  node.first_value = channel_count_;
  node.channel_count = n;
  for (std::size_t i = 0; i < n; ++i) {
    const Token t = Next();
    const auto it = std::find_if(kChannelNames.begin(), kChannelNames.end(),
                                 [&](std::string_view c) { return SameWord(c, t.text); });
    if (it == kChannelNames.end()) {
      return Error(t.line, "CHANNELS " + std::to_string(n) + " wants " + std::to_string(n) +
                               " channel names among Xposition, Yposition, Zposition, Xrotation, "
                               "Yrotation, Zrotation; " +
                               (t.text.empty() ? std::string("the file ends")
                                               : Quoted(t.text) + " is not one"));
    }
    const auto c = static_cast<Channel>(it - kChannelNames.begin());
    if (std::find(node.channels.begin(), node.channels.begin() + i, c) !=
        node.channels.begin() + i) {
      return Error(t.line, "CHANNELS lists " + std::string(*it) + " twice");
    }
    node.channels[i] = c;
    rotation_.push_back(IsRotation(c));
  }
  channel_count_ += n;
  return Status::Ok();
}

Status Reader::ReadMotionHeader() {
  const Token motion = Next();
  if (SameWord(motion.text, "ROOT")) {
    return Error(motion.line, "a second ROOT: one skeleton per file, please");
  }
  if (!SameWord(motion.text, "MOTION")) {
    return Error(motion.line, "expected MOTION after the hierarchy, found " +
                                  (motion.text.empty() ? std::string("the end of the file")
                                                       : Quoted(motion.text)));
  }
  if (auto s = Expect("Frames:"); !s.ok()) return s;
  const Token frames = Next();
  if (!ParseCount(frames.text, frame_count_) || frame_count_ < 1 || frame_count_ > kMaxBvhFrames) {
    return Error(frames.line, "Frames: wants a count from 1 to " + std::to_string(kMaxBvhFrames) +
                                  ", not " + Quoted(frames.text));
  }
  if (auto s = Expect("Frame"); !s.ok()) return s;
  if (auto s = Expect("Time:"); !s.ok()) return s;
  const Token time = Next();
  if (!ParseNumber(time.text, frame_time_s_) || !(frame_time_s_ > 0) ||
      !(frame_time_s_ <= kMaxBvhFrameTimeS)) {
    return Error(time.line,
                 "Frame Time: wants seconds above 0 and at most 1, not " + Quoted(time.text));
  }
  if (channel_count_ == 0) {
    return Error(time.line, "the hierarchy has no channels: no motion to read");
  }
  while (pos_ < text_.size() && IsBlank(text_[pos_])) ++pos_;
  if (pos_ < text_.size() && text_[pos_] != '\n') {
    return Error(line_, "unexpected " + Quoted(Next().text) + " after the frame time");
  }
  return Status::Ok();
}

bool Reader::NextNonBlankLine(std::string_view& line, std::size_t& line_no) {
  while (pos_ < text_.size()) {
    if (text_[pos_] == '\n') {  // the end of the line before
      PassNewline();
      continue;
    }
    const void* nl = std::memchr(text_.data() + pos_, '\n', text_.size() - pos_);
    const std::size_t end =
        nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - text_.data()) : text_.size();
    line = text_.substr(pos_, end - pos_);
    line_no = line_;
    pos_ = end;
    if (std::any_of(line.begin(), line.end(), [](char c) { return !IsBlank(c); })) return true;
  }
  return false;
}

std::string Reader::ChannelName(std::size_t index) const {
  for (const Node& n : nodes_) {
    if (index >= n.first_value && index < n.first_value + n.channel_count) {
      return n.name + " " +
             std::string(
                 kChannelNames[static_cast<std::size_t>(n.channels[index - n.first_value])]);
    }
  }
  return "?";
}

Status Reader::CheckValue(std::size_t index, std::string_view token, double v,
                          std::size_t line) const {
  const bool rotation = rotation_[index];
  if (std::isfinite(v) && (!rotation || std::abs(v) <= kMaxBvhAngleDeg)) return Status::Ok();
  const std::string where = "frame " + std::to_string(frames_read_ + 1) + ", value " +
                            std::to_string(index + 1) + " (" + ChannelName(index) + ") " +
                            Quoted(token);
  if (!std::isfinite(v)) return Error(line, where + " is not a finite number");
  return Error(line, where + " is beyond +-100000 degrees");
}

Status Reader::ReadFrame(std::vector<double>& values) {
  std::string_view line;
  std::size_t line_no = 0;
  if (frames_read_ >= frame_count_ || !NextNonBlankLine(line, line_no)) {
    return Error(line_, "the file ends after " + std::to_string(frames_read_) + " of the " +
                            std::to_string(frame_count_) + " frames 'Frames:' announces");
  }
  values.resize(channel_count_);
  std::size_t count = 0;
  const char* p = line.data();
  const char* const end = p + line.size();
  while (true) {
    while (p < end && IsBlank(*p)) ++p;
    if (p == end) break;
    const char* start = p;
    while (p < end && !IsBlank(*p)) ++p;
    if (count < channel_count_) {
      const std::string_view token(start, static_cast<std::size_t>(p - start));
      double v = 0;
      if (!ParseNumber(token, v)) {
        return Error(line_no, "frame " + std::to_string(frames_read_ + 1) + ", value " +
                                  std::to_string(count + 1) + " (" + ChannelName(count) + ") " +
                                  Quoted(token) + " is not a number");
      }
      if (auto s = CheckValue(count, token, v, line_no); !s.ok()) return s;
      values[count] = v;
    }
    ++count;
  }
  if (count != channel_count_) {
    return Error(line_no, "frame " + std::to_string(frames_read_ + 1) + " has " +
                              std::to_string(count) + " numbers; the hierarchy's channels want " +
                              std::to_string(channel_count_));
  }
  ++frames_read_;
  return Status::Ok();
}

Status Reader::ReadEnd() {
  std::string_view line;
  std::size_t line_no = 0;
  if (NextNonBlankLine(line, line_no)) {
    return Error(line_no, "more frame lines than the " + std::to_string(frame_count_) +
                              " 'Frames:' announces");
  }
  return Status::Ok();
}

}  // namespace emotion::bvh
