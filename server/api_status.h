// The server's error values. The motion domain's emotion::Status has no notion of who is calling;
// the API adds "who are you" (kUnauthenticated) and "you may not" (kPermissionDenied). Everything
// on a request path returns ApiStatus / ApiResult<T>; ToGrpcStatus (grpc_status.h) is the one
// place that turns them into a grpc::Status.
#pragma once

#include <string>
#include <utility>
#include <variant>

#include "emotion/status.h"

namespace emotion::server {

enum class ApiCode {
  kOk = 0,
  kInvalidArgument,     // bad input; the message says what and where
  kNotFound,            // an unknown id or name
  kAlreadyExists,       // a name that is taken
  kUnauthenticated,     // no token, or an unknown or expired one
  kPermissionDenied,    // a valid caller who may not do this
  kFailedPrecondition,  // valid, but not in the current state (a finished session, say)
  kResourceExhausted,   // too many failed log-ins, a full queue
  kUnavailable,         // shutting down
  kInternal,            // storage failed; the message is for the operator's log
};

class [[nodiscard]] ApiStatus {
 public:
  ApiStatus() = default;
  ApiStatus(ApiCode code, std::string message) : code_(code), message_(std::move(message)) {}
  // A domain error keeps its message; its code maps as docs/server.md (errors) says.
  ApiStatus(const Status& s);  // NOLINT: implicit, so `return domain_status;` works

  static ApiStatus Ok() { return {}; }
  static ApiStatus InvalidArgument(std::string m) { return {ApiCode::kInvalidArgument, std::move(m)}; }
  static ApiStatus NotFound(std::string m) { return {ApiCode::kNotFound, std::move(m)}; }
  static ApiStatus AlreadyExists(std::string m) { return {ApiCode::kAlreadyExists, std::move(m)}; }
  static ApiStatus Unauthenticated(std::string m) { return {ApiCode::kUnauthenticated, std::move(m)}; }
  static ApiStatus PermissionDenied(std::string m) { return {ApiCode::kPermissionDenied, std::move(m)}; }
  static ApiStatus FailedPrecondition(std::string m) {
    return {ApiCode::kFailedPrecondition, std::move(m)};
  }
  static ApiStatus ResourceExhausted(std::string m) {
    return {ApiCode::kResourceExhausted, std::move(m)};
  }
  static ApiStatus Unavailable(std::string m) { return {ApiCode::kUnavailable, std::move(m)}; }
  static ApiStatus Internal(std::string m) { return {ApiCode::kInternal, std::move(m)}; }

  bool ok() const { return code_ == ApiCode::kOk; }
  ApiCode code() const { return code_; }
  const std::string& message() const { return message_; }
  ApiStatus WithContext(const std::string& where) const {
    return ok() ? *this : ApiStatus(code_, where + ": " + message_);
  }

 private:
  ApiCode code_ = ApiCode::kOk;
  std::string message_;
};

// A value or the reason there is none. Access value() only after checking ok().
template <typename T>
class [[nodiscard]] ApiResult {
 public:
  ApiResult(T value) : v_(std::move(value)) {}  // NOLINT: implicit by design
  ApiResult(ApiStatus status) : v_(std::move(status)) {}  // NOLINT
  ApiResult(const Status& status) : v_(ApiStatus(status)) {}  // NOLINT
  template <typename U>
  ApiResult(Result<U>&& r)  // NOLINT: a domain result carries over
      : v_(r.ok() ? std::variant<T, ApiStatus>(T(std::move(r).value()))
                  : std::variant<T, ApiStatus>(ApiStatus(r.status()))) {}

  bool ok() const { return std::holds_alternative<T>(v_); }
  ApiStatus status() const { return ok() ? ApiStatus() : std::get<ApiStatus>(v_); }
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  std::variant<T, ApiStatus> v_;
};

}  // namespace emotion::server
