// The two engines behind storage::Database (database.h). Internal to the storage library.
#pragma once

#include <libpq-fe.h>

#include <memory>
#include <string>
#include <vector>

#include "server/storage/database.h"

namespace emotion::storage {

// A PostgreSQL connection string (URL or key=value) as libpq reads it, parsed once.
class PgConninfo {
 public:
  explicit PgConninfo(std::string_view text);
  ~PgConninfo() { PQconninfoFree(options_); }
  PgConninfo(const PgConninfo&) = delete;
  PgConninfo& operator=(const PgConninfo&) = delete;

  // libpq read it (known keywords, a well-formed URL).
  bool ok() const { return options_ != nullptr; }
  // postgresql://user@host:port/dbname: what may be shown, without any secret.
  std::string Shown() const;
  // The values of password and sslpassword, to take out of libpq's messages.
  std::vector<std::string> Secrets() const;

 private:
  PQconninfoOption* options_ = nullptr;
};

Result<std::unique_ptr<Database>> OpenSqlite(const std::string& path,
                                             const Database::Options& options);
Result<std::unique_ptr<Database>> OpenPostgres(const std::string& conninfo,
                                               const Database::Options& options);

}  // namespace emotion::storage
