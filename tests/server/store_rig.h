// A Store on the test's own database (an SQLite file in a temporary folder, or a PostgreSQL
// database of its own in the server-pg run), for the tests of the storage under the server.
#pragma once

#include <catch2/catch.hpp>
#include <memory>
#include <string>

#include "server/store/store.h"
#include "temp_dir.h"
#include "test_database.h"

namespace emotion::testing {

struct StoreRig {
  // `limits`: the minimum by default; the real (interactive) ones where a test times log-ins.
  explicit StoreRig(const std::string& file,
                    server::PasswordLimits limits = server::PasswordLimits::Minimum())
      : database(dir, file) {
    server::Store::Options so;
    so.path = database.target();
    so.accounts.password_limits = limits;
    auto opened = server::Store::Open(so);
    REQUIRE(opened.ok());
    store = std::move(*opened);
  }
  const std::string& path() const { return database.target(); }
  // A calibrate session of a new player (a patient has one open session at a time).
  std::int64_t Session(const std::string& player_name) {
    auto player =
        store->accounts().CreateAccount(player_name, "password123", server::Role::kPlayer, "");
    REQUIRE(player.ok());
    auto s = store->sessions().CreateSession({.patient_id = player->id,
                                              .routine_id = "sun-salutation",
                                              .mode = server::SessionMode::kCalibrate,
                                              .started_by = player->id});
    REQUIRE(s.ok());
    return s->id;
  }
  TempDir dir;
  TestDatabase database;
  std::unique_ptr<server::Store> store;
};

}  // namespace emotion::testing
