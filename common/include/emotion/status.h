// Errors as values. A status is ok or carries a code and a message for the person who must fix
// the input; a result is a value or a non-ok status. Nothing in common/ throws on bad input.
//
// One template serves every layer: BasicStatus<Code> and BasicResult<T, Code> over an enum of
// codes. The motion domain uses ErrorCode (Status, Result<T>); the server adds its own codes
// (server/model/api_status.h). A layer that may take the errors of another declares
//   Code MapCode(OtherCode, std::type_identity<Code>)
// next to its enum; then a status or result of the other layer converts implicitly, keeping the
// message, so `return domain_status;` works where an ApiStatus is returned.
#pragma once

#include <cassert>
#include <concepts>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>

namespace emotion {

enum class ErrorCode {
  kOk = 0,
  kInvalidArgument,     // the caller's input is malformed or out of range
  kNotFound,            // a named thing (file, routine, segment) does not exist
  kCorrupt,             // stored bytes fail their checks (magic, checksum, structure)
  kIo,                  // the operating system refused a read or write
  kUnsupported,         // a valid input we do not handle (a newer file version, say)
  kFailedPrecondition,  // the call is valid but not in the current state
  kBusy,                // held elsewhere for now (a row another transaction locks): try again
};

// Whether codes of `From` map onto codes of `To` (see MapCode above).
template <typename From, typename To>
concept MapsTo = requires(From c) {
  { MapCode(c, std::type_identity<To>{}) } -> std::same_as<To>;
};

template <typename Code>
class [[nodiscard]] BasicStatus {
 public:
  BasicStatus() = default;  // ok
  BasicStatus(Code code, std::string message) : code_(code), message_(std::move(message)) {}
  template <typename Other>
  requires MapsTo<Other, Code> BasicStatus(
      const BasicStatus<Other>& other)  // NOLINT: implicit by design
      : code_(MapCode(other.code(), std::type_identity<Code>{})), message_(other.message()) {}

  static BasicStatus Ok() { return {}; }
  // One factory per code the enum has.
  static BasicStatus InvalidArgument(std::string m) {
    return {Code::kInvalidArgument, std::move(m)};
  }
  static BasicStatus NotFound(std::string m) { return {Code::kNotFound, std::move(m)}; }
  static BasicStatus FailedPrecondition(std::string m) {
    return {Code::kFailedPrecondition, std::move(m)};
  }
  static BasicStatus Corrupt(std::string m) requires requires { Code::kCorrupt; }
  { return {Code::kCorrupt, std::move(m)}; }
  static BasicStatus Io(std::string m) requires requires { Code::kIo; }
  { return {Code::kIo, std::move(m)}; }
  static BasicStatus Unsupported(std::string m) requires requires { Code::kUnsupported; }
  { return {Code::kUnsupported, std::move(m)}; }
  static BasicStatus Busy(std::string m) requires requires { Code::kBusy; }
  { return {Code::kBusy, std::move(m)}; }
  static BasicStatus AlreadyExists(std::string m) requires requires { Code::kAlreadyExists; }
  { return {Code::kAlreadyExists, std::move(m)}; }
  static BasicStatus Unauthenticated(std::string m) requires requires { Code::kUnauthenticated; }
  { return {Code::kUnauthenticated, std::move(m)}; }
  static BasicStatus PermissionDenied(std::string m) requires requires { Code::kPermissionDenied; }
  { return {Code::kPermissionDenied, std::move(m)}; }
  static BasicStatus ResourceExhausted(std::string m) requires requires {
    Code::kResourceExhausted;
  }
  { return {Code::kResourceExhausted, std::move(m)}; }
  static BasicStatus Unavailable(std::string m) requires requires { Code::kUnavailable; }
  { return {Code::kUnavailable, std::move(m)}; }
  static BasicStatus Internal(std::string m) requires requires { Code::kInternal; }
  { return {Code::kInternal, std::move(m)}; }

  bool ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }

  // Prefixes the message with where the error happened: "expert.take: block 3: checksum...".
  BasicStatus WithContext(const std::string& where) const {
    if (ok()) return *this;
    return {code_, where + ": " + message_};
  }

 private:
  Code code_ = Code::kOk;
  std::string message_;
};

// A value or the reason there is none. Access value() only after checking ok().
template <typename T, typename Code>
class [[nodiscard]] BasicResult {
 public:
  BasicResult(T value) : v_(std::move(value)) {}  // NOLINT: implicit by design, like absl::StatusOr
  BasicResult(BasicStatus<Code> status) : v_(std::move(status)) {  // NOLINT
    assert(!std::get<BasicStatus<Code>>(v_).ok());
  }
  template <typename Other>
  requires MapsTo<Other, Code> BasicResult(const BasicStatus<Other>& status)  // NOLINT
      : BasicResult(BasicStatus<Code>(status)) {}
  // Another layer's result carries over, its value converted.
  template <typename U, typename Other>
  requires(MapsTo<Other, Code>&& std::constructible_from<T, U&&>)
      BasicResult(BasicResult<U, Other>&& r)  // NOLINT
      : v_(r.ok() ? std::variant<T, BasicStatus<Code>>(T(std::move(r).value()))
                  : std::variant<T, BasicStatus<Code>>(BasicStatus<Code>(r.status()))) {}

  bool ok() const { return std::holds_alternative<T>(v_); }
  const BasicStatus<Code>& status() const {
    static const BasicStatus<Code> kOk;
    return ok() ? kOk : std::get<BasicStatus<Code>>(v_);
  }
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  std::variant<T, BasicStatus<Code>> v_;
};

using Status = BasicStatus<ErrorCode>;
template <typename T>
using Result = BasicResult<T, ErrorCode>;

}  // namespace emotion
