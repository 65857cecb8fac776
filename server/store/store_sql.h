// What the stores' .cpp files share: a storage error as an API status, and stepping a statement
// through its rows. Private to store/: no header includes it, and nothing outside the room.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/model/api_status.h"
#include "server/model/model.h"
#include "server/storage/database.h"

namespace emotion::server {

// A storage failure as the API's: a row another transaction held too long is UNAVAILABLE (the
// caller may try again), anything else INTERNAL.
inline ApiStatus Db(const Status& s) {
  if (s.code() == ErrorCode::kBusy) return ApiStatus::Unavailable("database busy: " + s.message());
  return ApiStatus::Internal("database: " + s.message());
}

// Steps a statement once: whether it gave a row.
inline ApiResult<bool> HasRow(storage::Statement& st) {
  auto step = st.Step();
  if (!step.ok()) return Db(step.status());
  return *step == storage::Statement::StepResult::kRow;
}

// Runs a prepared statement to its end: `from_row` (giving an ApiResult<T>) of each row, in order.
template <typename T, typename F>
ApiResult<std::vector<T>> AllRows(storage::Statement& st, F&& from_row) {
  std::vector<T> out;
  for (;;) {
    auto row = HasRow(st);
    if (!row.ok()) return row.status();
    if (!*row) return out;
    ApiResult<T> value = from_row(st);
    if (!value.ok()) return value.status();
    out.push_back(std::move(*value));
  }
}

// Runs an INSERT ... RETURNING of one row to its end: the value of its first column, or nothing
// when no row was inserted (ON CONFLICT DO NOTHING). Stepped to the end so that an error of the
// commit that ends an SQLite statement outside a transaction is seen here.
inline ApiResult<std::optional<std::int64_t>> InsertReturning(storage::Statement& st) {
  auto row = HasRow(st);
  if (!row.ok()) return row.status();
  std::optional<std::int64_t> value;
  if (*row) value = st.ColumnInt(0);
  if (*row) {
    auto more = HasRow(st);
    if (!more.ok()) return more.status();
    if (*more) return ApiStatus::Internal("database: an insert returned more than one row");
  }
  return value;
}

// Text the database is to keep: PostgreSQL text cannot hold a NUL byte, so neither engine takes
// one.
inline ApiStatus NoNul(std::string_view text, const char* what) {
  if (text.find('\0') == std::string_view::npos) return ApiStatus::Ok();
  return ApiStatus::InvalidArgument(std::string(what) + " holds a NUL byte");
}

// A number that may be absent, as NULL.
inline void BindOptional(storage::Statement& st, int index, const std::optional<double>& value) {
  if (value) {
    st.Bind(index, *value);
  } else {
    st.BindNull(index);
  }
}
inline std::optional<double> OptionalDouble(const storage::Statement& st, int column) {
  if (st.ColumnIsNull(column)) return std::nullopt;
  return st.ColumnDouble(column);
}

// A session state as the database holds it (emotion.v1.SessionState's numbers).
inline std::int64_t Bound(SessionState state) { return static_cast<std::int64_t>(state); }

}  // namespace emotion::server
