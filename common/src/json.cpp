#include "emotion/json.h"

#include <charconv>
#include <cmath>

namespace emotion {

const std::string& JsonValue::String() const {
  static const std::string kEmpty;
  return type_ == Type::kString ? string_ : kEmpty;
}

const std::vector<JsonValue>& JsonValue::Array() const {
  static const std::vector<JsonValue> kEmpty;
  return type_ == Type::kArray ? array_ : kEmpty;
}

const std::map<std::string, JsonValue, std::less<>>& JsonValue::Object() const {
  static const std::map<std::string, JsonValue, std::less<>> kEmpty;
  return type_ == Type::kObject ? object_ : kEmpty;
}

const JsonValue& JsonValue::operator[](std::string_view key) const {
  static const JsonValue kNull;
  if (type_ != Type::kObject) return kNull;
  const auto it = object_.find(key);
  return it == object_.end() ? kNull : it->second;
}

class JsonParser {
 public:
  explicit JsonParser(std::string_view text) : s_(text) {}

  Status Error(const std::string& what) const {
    return Status::InvalidArgument("JSON at byte " + std::to_string(i_) + ": " + what);
  }

  void SkipSpace() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\n' || s_[i_] == '\r' || s_[i_] == '\t'))
      ++i_;
  }

  bool Literal(std::string_view word) {
    if (s_.substr(i_, word.size()) != word) return false;
    i_ += word.size();
    return true;
  }

  Status ParseString(std::string& out) {
    ++i_;  // opening quote
    while (i_ < s_.size()) {
      const char c = s_[i_++];
      if (c == '"') return Status::Ok();
      if (static_cast<unsigned char>(c) < 0x20) return Error("control character in a string");
      if (c != '\\') {
        out.push_back(c);
        continue;
      }
      if (i_ >= s_.size()) break;
      const char e = s_[i_++];
      switch (e) {
        case '"':
          out.push_back('"');
          break;
        case '\\':
          out.push_back('\\');
          break;
        case '/':
          out.push_back('/');
          break;
        case 'b':
          out.push_back('\b');
          break;
        case 'f':
          out.push_back('\f');
          break;
        case 'n':
          out.push_back('\n');
          break;
        case 'r':
          out.push_back('\r');
          break;
        case 't':
          out.push_back('\t');
          break;
        case 'u': {
          unsigned code = 0;
          if (i_ + 4 > s_.size()) return Error("short \\u escape");
          const auto [p, ec] = std::from_chars(s_.data() + i_, s_.data() + i_ + 4, code, 16);
          if (ec != std::errc() || p != s_.data() + i_ + 4) return Error("bad \\u escape");
          i_ += 4;
          // Encode as UTF-8 (surrogate pairs are kept as two 3-byte sequences: enough here).
          if (code < 0x80) {
            out.push_back(static_cast<char>(code));
          } else if (code < 0x800) {
            out.push_back(static_cast<char>(0xC0 | (code >> 6)));
            out.push_back(static_cast<char>(0x80 | (code & 0x3F)));
          } else {
            out.push_back(static_cast<char>(0xE0 | (code >> 12)));
            out.push_back(static_cast<char>(0x80 | ((code >> 6) & 0x3F)));
            out.push_back(static_cast<char>(0x80 | (code & 0x3F)));
          }
          break;
        }
        default:
          return Error(std::string("unknown escape \\") + e);
      }
    }
    return Error("unterminated string");
  }

  Status ParseValue(JsonValue& v, int depth) {
    if (depth > kMaxJsonDepth) return Error("nested deeper than " + std::to_string(kMaxJsonDepth));
    SkipSpace();
    if (i_ >= s_.size()) return Error("unexpected end");
    const char c = s_[i_];
    if (c == '{') {
      v.type_ = JsonValue::Type::kObject;
      ++i_;
      SkipSpace();
      if (i_ < s_.size() && s_[i_] == '}') return ++i_, Status::Ok();
      while (true) {
        SkipSpace();
        if (i_ >= s_.size() || s_[i_] != '"') return Error("expected a member name");
        std::string key;
        if (auto s = ParseString(key); !s.ok()) return s;
        SkipSpace();
        if (i_ >= s_.size() || s_[i_] != ':') return Error("expected ':'");
        ++i_;
        JsonValue member;
        if (auto s = ParseValue(member, depth + 1); !s.ok()) return s;
        v.object_[std::move(key)] = std::move(member);
        SkipSpace();
        if (i_ < s_.size() && s_[i_] == ',') {
          ++i_;
          continue;
        }
        if (i_ < s_.size() && s_[i_] == '}') {
          ++i_;
          return Status::Ok();
        }
        return Error("expected ',' or '}'");
      }
    }
    if (c == '[') {
      v.type_ = JsonValue::Type::kArray;
      ++i_;
      SkipSpace();
      if (i_ < s_.size() && s_[i_] == ']') return ++i_, Status::Ok();
      while (true) {
        JsonValue item;
        if (auto s = ParseValue(item, depth + 1); !s.ok()) return s;
        v.array_.push_back(std::move(item));
        SkipSpace();
        if (i_ < s_.size() && s_[i_] == ',') {
          ++i_;
          continue;
        }
        if (i_ < s_.size() && s_[i_] == ']') {
          ++i_;
          return Status::Ok();
        }
        return Error("expected ',' or ']'");
      }
    }
    if (c == '"') {
      v.type_ = JsonValue::Type::kString;
      return ParseString(v.string_);
    }
    if (Literal("true")) {
      v.type_ = JsonValue::Type::kBool;
      v.bool_ = true;
      return Status::Ok();
    }
    if (Literal("false")) {
      v.type_ = JsonValue::Type::kBool;
      return Status::Ok();
    }
    if (Literal("null")) return Status::Ok();
    // A number: from_chars accepts what JSON allows except a leading '+', which JSON refuses.
    if (c == '-' || (c >= '0' && c <= '9')) {
      double d = 0;
      const auto [p, ec] = std::from_chars(s_.data() + i_, s_.data() + s_.size(), d);
      if (ec != std::errc() || !std::isfinite(d)) return Error("bad number");
      i_ = static_cast<std::size_t>(p - s_.data());
      v.type_ = JsonValue::Type::kNumber;
      v.number_ = d;
      return Status::Ok();
    }
    return Error(std::string("unexpected '") + c + "'");
  }

  Result<JsonValue> Run() {
    if (s_.size() > kMaxJsonBytes) return Status::InvalidArgument("JSON document over 16 MiB");
    JsonValue v;
    if (auto s = ParseValue(v, 0); !s.ok()) return s;
    SkipSpace();
    if (i_ != s_.size()) return Error("text after the document");
    return v;
  }

 private:
  std::string_view s_;
  std::size_t i_ = 0;
};

Result<JsonValue> JsonValue::Parse(std::string_view text) { return JsonParser(text).Run(); }

}  // namespace emotion
