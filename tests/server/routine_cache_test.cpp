// The parsed-routine cache over a real store: one parse per routine, shared by every caller.
#include "server/live/routine_cache.h"

#include <catch2/catch.hpp>
#include <thread>
#include <vector>

#include "server/store/store.h"
#include "temp_dir.h"
#include "test_database.h"

namespace emotion::server {
namespace {

std::unique_ptr<Store> OpenStore(const emotion::testing::TestDatabase& db) {
  Store::Options options;
  options.path = db.target();
  options.accounts.password_limits = PasswordLimits::Minimum();
  auto store = Store::Open(options);
  REQUIRE(store.ok());
  return std::move(*store);
}

TEST_CASE("routine cache: the built-in routine is parsed once and shared") {
  emotion::testing::TempDir dir;
  emotion::testing::TestDatabase db(dir, "cache.db");
  auto store = OpenStore(db);
  RoutineCache cache(*store);

  auto first = cache.Get("sun-salutation");
  REQUIRE(first.ok());
  CHECK((*first)->routine.id == "sun-salutation");
  CHECK((*first)->routine.milestones.size() == 12);
  CHECK_FALSE((*first)->expert->frames.empty());

  // Callers on several threads at once get the same parsed routine, not each their own.
  std::vector<const ParsedRoutine*> seen(4, nullptr);
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < seen.size(); ++i) {
    threads.emplace_back([&, i] {
      auto again = cache.Get("sun-salutation");
      if (again.ok()) seen[i] = again->get();
    });
  }
  for (auto& t : threads) t.join();
  for (const ParsedRoutine* p : seen) CHECK(p == first->get());
}

TEST_CASE("routine cache: an unknown routine is NOT_FOUND, and is not remembered as missing") {
  emotion::testing::TempDir dir;
  emotion::testing::TestDatabase db(dir, "cache.db");
  auto store = OpenStore(db);
  RoutineCache cache(*store);
  auto missing = cache.Get("no-such-routine");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.status().code() == ApiCode::kNotFound);

  // Stored afterwards under that id (a copy of the built-in one), it is found.
  auto builtin = store->routines().GetRoutine("sun-salutation");
  REQUIRE(builtin.ok());
  RoutineRecord copy = *builtin;
  copy.id = "no-such-routine";
  const std::string line = "routine sun-salutation";
  const auto at = copy.source_text.find(line);
  REQUIRE(at != std::string::npos);
  copy.source_text.replace(at, line.size(), "routine no-such-routine");
  REQUIRE(store->routines().AddRoutine(copy, std::nullopt).ok());
  auto found = cache.Get("no-such-routine");
  REQUIRE(found.ok());
  CHECK((*found)->routine.id == "no-such-routine");
}

TEST_CASE("routine cache: it keeps a bounded number of routines, the least recently used going") {
  emotion::testing::TempDir dir;
  emotion::testing::TestDatabase db(dir, "cache.db");
  auto store = OpenStore(db);
  RoutineCache cache(*store, 3);
  auto builtin = store->routines().GetRoutine("sun-salutation");
  REQUIRE(builtin.ok());
  const std::string line = "routine sun-salutation";
  for (int i = 0; i < 5; ++i) {
    RoutineRecord copy = *builtin;
    copy.id = "copy-" + std::to_string(i);
    copy.source_text.replace(copy.source_text.find(line), line.size(), "routine " + copy.id);
    REQUIRE(store->routines().AddRoutine(copy, std::nullopt).ok());
  }
  auto kept = cache.Get("copy-0");
  REQUIRE(kept.ok());
  for (int i = 1; i < 5; ++i) {
    REQUIRE(cache.Get("copy-" + std::to_string(i)).ok());
    REQUIRE(cache.Get("copy-0").ok());  // used again: the others go first
    CHECK(cache.size() <= 3);
  }
  // Still the same parsed copy-0 throughout, and one evicted routine parses again when asked.
  CHECK(cache.Get("copy-0")->get() == kept->get());
  auto again = cache.Get("copy-1");
  REQUIRE(again.ok());
  CHECK((*again)->routine.id == "copy-1");
  CHECK(cache.size() == 3);
}

}  // namespace
}  // namespace emotion::server
