// The parsed-routine cache over a real store: one parse per routine, shared by every caller.
#include <catch2/catch.hpp>

#include <thread>
#include <vector>

#include "routine_cache.h"
#include "store.h"
#include "temp_dir.h"

namespace emotion::server {
namespace {

std::unique_ptr<Store> OpenStore(const emotion::testing::TempDir& dir) {
  Store::Options options;
  options.path = dir.file("cache.db");
  options.password_limits = PasswordLimits::Minimum();
  auto store = Store::Open(options);
  REQUIRE(store.ok());
  return std::move(*store);
}

TEST_CASE("routine cache: the built-in routine is parsed once and shared") {
  emotion::testing::TempDir dir;
  auto store = OpenStore(dir);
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
  auto store = OpenStore(dir);
  RoutineCache cache(*store);
  auto missing = cache.Get("no-such-routine");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.status().code() == ApiCode::kNotFound);

  // Stored afterwards under that id (a copy of the built-in one), it is found.
  auto builtin = store->GetRoutine("sun-salutation");
  REQUIRE(builtin.ok());
  RoutineRecord copy = *builtin;
  copy.id = "no-such-routine";
  const std::string line = "routine sun-salutation";
  const auto at = copy.source_text.find(line);
  REQUIRE(at != std::string::npos);
  copy.source_text.replace(at, line.size(), "routine no-such-routine");
  REQUIRE(store->AddRoutine(copy, std::nullopt).ok());
  auto found = cache.Get("no-such-routine");
  REQUIRE(found.ok());
  CHECK((*found)->routine.id == "no-such-routine");
}

}  // namespace
}  // namespace emotion::server
