// The two engines behind storage::Database (database.h). Internal to the storage library.
#pragma once

#include <memory>
#include <string>

#include "storage/database.h"

namespace emotion::storage {

Result<std::unique_ptr<Database>> OpenSqlite(const std::string& path,
                                             const Database::Options& options);
Result<std::unique_ptr<Database>> OpenPostgres(const std::string& conninfo,
                                               const Database::Options& options);

}  // namespace emotion::storage
