// A small JSON reader (RFC 8259) for the documents E-Motion itself writes (feedback), read back by
// the client and emotionctl. Bounded: input size, nesting depth and string lengths are limited,
// so untrusted input cannot exhaust memory or the stack.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/status.h"

namespace emotion {

class JsonValue {
 public:
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject };

  JsonValue() = default;
  Type type() const { return type_; }
  bool is_null() const { return type_ == Type::kNull; }

  // Typed access with a fallback for a missing or differently typed value.
  double Number(double fallback = 0) const { return type_ == Type::kNumber ? number_ : fallback; }
  bool Bool(bool fallback = false) const { return type_ == Type::kBool ? bool_ : fallback; }
  const std::string& String() const;
  const std::vector<JsonValue>& Array() const;
  // The member `key` of an object; a null value when absent or not an object.
  const JsonValue& operator[](std::string_view key) const;
  const std::map<std::string, JsonValue, std::less<>>& Object() const;

  static Result<JsonValue> Parse(std::string_view text);

 private:
  friend class JsonParser;
  Type type_ = Type::kNull;
  bool bool_ = false;
  double number_ = 0;
  std::string string_;
  std::vector<JsonValue> array_;
  std::map<std::string, JsonValue, std::less<>> object_;
};

inline constexpr std::size_t kMaxJsonBytes = 16u << 20;
inline constexpr int kMaxJsonDepth = 64;

}  // namespace emotion
