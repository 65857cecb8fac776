// Upgrades from every released version: the database each release's server made
// (tests/data/upgrades/, made by make-fixture.sh), opened by today's server, serves what the
// release's server served of it (upgrade_snapshot.h), and an upgrade that fails leaves it as it
// was.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/routines.grpc.pb.h"
#include "server/server.h"
#include "server/storage/database.h"
#include "server/storage/migrations.h"
#include "temp_dir.h"
#include "test_database.h"
#include "upgrade_snapshot.h"

namespace emotion::testing {
namespace {

const std::string kFixtures = std::string(EMOTION_SOURCE_DIR) + "/tests/data/upgrades/";
constexpr const char* kFixtureAdmin = "upgrade-admin";
constexpr const char* kFixturePassword = "upgrade fixture password";

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  INFO(path);
  REQUIRE(in);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The fixture `name` (kept xz-compressed, as name.xz) unpacked to `out`.
void Unpack(const std::string& name, const std::string& out) {
  const std::string command =
      "xz --decompress --stdout '" + kFixtures + name + ".xz' > '" + out + "'";
  INFO(command);
  REQUIRE(std::system(command.c_str()) == 0);
}

std::vector<SnapshotBlock> Expected(const std::string& version) {
  auto blocks = ParseSnapshot(ReadFile(kFixtures + version + "/snapshot.txt"));
  REQUIRE(blocks.status().message() == "");
  return *blocks;
}

// Today's server on `db` (upgrading it as it starts), read as the release's was.
std::vector<std::string> ServeAndCompare(const std::string& db,
                                         const std::vector<SnapshotBlock>& expected) {
  server::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.db_path = db;
  auto server = server::Server::Start(options);
  REQUIRE(server.status().message() == "");
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  auto channel = grpc::CreateCustomChannel("127.0.0.1:" + std::to_string((*server)->port()),
                                           grpc::InsecureChannelCredentials(), args);
  auto actual = TakeSnapshot(channel, kFixtureAdmin, kFixturePassword);
  REQUIRE(actual.status().message() == "");
  std::vector<std::string> differences = CompareSnapshots(expected, *actual);
  // The built-in routines are this program's, whatever the release put in.
  v1::LoginRequest login;
  login.set_name(kFixtureAdmin);
  login.set_password(kFixturePassword);
  v1::LoginResponse admin;
  grpc::ClientContext login_ctx;
  REQUIRE(v1::Accounts::NewStub(channel)->Login(&login_ctx, login, &admin).ok());
  auto routines = v1::Routines::NewStub(channel);
  for (const std::string& id : BuiltinRoutineIds()) {
    v1::GetRoutineRequest req;
    req.set_id(id);
    v1::Routine routine;
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", "Bearer " + admin.token());
    const grpc::Status s = routines->GetRoutine(&ctx, req, &routine);
    auto expert = BuiltinExpertTake(id);
    REQUIRE(expert.ok());
    if (!s.ok() || routine.source_text() != BuiltinRoutineText(id) ||
        routine.expert_take() != EncodeTake(*expert)) {
      differences.push_back("built-in routine " + id +
                            " is not this program's: " + s.error_message());
    }
  }
  (*server)->Shutdown();
  return differences;
}

int SchemaVersionOf(const std::string& db) {
  auto open = storage::Database::Open(db, {});
  REQUIRE(open.status().message() == "");
  auto version = storage::SchemaVersion(**open);
  REQUIRE(version.ok());
  return *version;
}

std::string Joined(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  return out;
}

TEST_CASE("upgrade: each release's SQLite database serves what that release served", "[sqlite]") {
  const int latest = static_cast<int>(storage::BuiltinMigrations(storage::Engine::kSqlite).size());
  for (const char* version : {"0.1", "0.2", "0.3", "0.4", "0.5"}) {
    DYNAMIC_SECTION("version " << version) {
      TempDir dir;
      const std::string db = dir.file("emotion.db");
      Unpack(std::string(version) + "/emotion.db", db);
      const std::vector<SnapshotBlock> expected = Expected(version);
      // The fixture holds the patients' sessions: a snapshot without them would compare nothing.
      CHECK(std::count_if(expected.begin(), expected.end(), [](const SnapshotBlock& b) {
              return b.title.rfind("take ", 0) == 0;
            }) == 2);
      const std::vector<std::string> differences = ServeAndCompare(db, expected);
      INFO(Joined(differences));
      CHECK(differences.empty());
      CHECK(SchemaVersionOf(db) == latest);
      // Again, now that it is upgraded: nothing is migrated twice.
      CHECK(ServeAndCompare(db, expected).empty());
    }
  }
}

TEST_CASE("upgrade: a failing migration leaves a release's database as it was, every step undone",
          "[sqlite]") {
  TempDir dir;
  const std::string db = dir.file("emotion.db");
  Unpack("0.4/emotion.db", db);
  const int before = SchemaVersionOf(db);
  REQUIRE(before == 1);
  std::vector<storage::Migration> migrations;
  for (const storage::Migration& m : storage::BuiltinMigrations(storage::Engine::kSqlite))
    migrations.push_back(m);
  const int broken = static_cast<int>(migrations.size()) + 1;
  migrations.push_back({broken, "9999_broken.sql",
                        "ALTER TABLE sessions ADD COLUMN extra INTEGER; "
                        "INSERT INTO nowhere VALUES (1);"});
  {
    auto open = storage::Database::Open(db, {});
    REQUIRE(open.ok());
    const Status s = storage::ApplyMigrations(**open, migrations);
    CHECK(s.message().find("9999_broken.sql") != std::string::npos);
    CHECK(*storage::SchemaVersion(**open) == before);
    auto gates =
        (*open)->Prepare("SELECT count(*) FROM sqlite_master WHERE name = 'session_gates'");
    REQUIRE(gates.ok());
    REQUIRE(gates->Step().ok());
    CHECK(gates->ColumnInt(0) == 0);  // migration 4's table, made before the failure, is gone
  }
  // Today's server then upgrades it and serves what 0.4 served.
  const std::vector<std::string> differences = ServeAndCompare(db, Expected("0.4"));
  INFO(Joined(differences));
  CHECK(differences.empty());
}

TEST_CASE("upgrade: a comparison finds a changed reply, a missing block and a changed take",
          "[sqlite]") {
  const std::vector<SnapshotBlock> expected = Expected("0.5");
  CHECK(CompareSnapshots(expected, expected).empty());
  for (const char* kind : {"session ", "take ", "accounts", "feedback "}) {
    std::vector<SnapshotBlock> changed = expected;
    auto block = std::find_if(changed.begin(), changed.end(),
                              [&](const SnapshotBlock& b) { return b.title.rfind(kind, 0) == 0; });
    REQUIRE(block != changed.end());
    const std::size_t digit = block->body.find_first_of("123456789");
    REQUIRE(digit != std::string::npos);
    block->body[digit] =
        block->body[digit] == '9' ? '8' : static_cast<char>(block->body[digit] + 1);
    INFO(kind);
    CHECK(CompareSnapshots(expected, changed).size() == 1);
    changed.erase(block);
    CHECK(CompareSnapshots(expected, changed).size() == 1);
  }
  // An account the older server listed and today's does not.
  std::vector<SnapshotBlock> fewer = expected;
  auto accounts = std::find_if(fewer.begin(), fewer.end(),
                               [](const SnapshotBlock& b) { return b.title == "accounts"; });
  REQUIRE(accounts != fewer.end());
  const std::size_t last = accounts->body.rfind("accounts {");
  REQUIRE(last != std::string::npos);
  REQUIRE(last > 0);
  accounts->body.erase(last);
  CHECK(CompareSnapshots(expected, fewer).size() == 1);
}

// A release's API from its descriptor set in the fixtures, or today's ("current") from the one
// tests/server/CMakeLists.txt makes.
std::unique_ptr<google::protobuf::DescriptorPool> ApiOf(const std::string& version) {
  google::protobuf::FileDescriptorSet set;
  const std::string bytes = ReadFile(version == "current" ? std::string(EMOTION_API_SET)
                                                          : kFixtures + version + "/api.pb");
  REQUIRE(!bytes.empty());
  REQUIRE(set.ParseFromString(bytes));
  auto pool = std::make_unique<google::protobuf::DescriptorPool>();
  for (const google::protobuf::FileDescriptorProto& file : set.file()) {
    INFO(version << " " << file.name());
    REQUIRE(pool->BuildFile(file) != nullptr);
  }
  return pool;
}

std::string TypeOf(const google::protobuf::FieldDescriptor& f) {
  std::string type = f.type_name();
  if (f.message_type() != nullptr) type = f.message_type()->full_name();
  if (f.enum_type() != nullptr) type = f.enum_type()->full_name();
  return std::string(f.is_repeated() ? "repeated " : "") + type;
}

// What an older client or agent relies on and `now` no longer has: a message, a field by number
// (name, type and cardinality the same), an enum value, a method (its types and streaming).
void FindRemoved(const google::protobuf::FileDescriptor& old_file,
                 const google::protobuf::DescriptorPool& now, std::vector<std::string>& removed) {
  std::vector<const google::protobuf::Descriptor*> messages;
  messages.reserve(old_file.message_type_count());
  for (int i = 0; i < old_file.message_type_count(); ++i)
    messages.push_back(old_file.message_type(i));
  for (std::size_t m = 0; m < messages.size(); ++m) {
    const google::protobuf::Descriptor& old_message = *messages[m];
    for (int i = 0; i < old_message.nested_type_count(); ++i)
      messages.push_back(old_message.nested_type(i));
    const google::protobuf::Descriptor* message =
        now.FindMessageTypeByName(old_message.full_name());
    if (message == nullptr) {
      removed.push_back("message " + old_message.full_name());
      continue;
    }
    for (int i = 0; i < old_message.field_count(); ++i) {
      const google::protobuf::FieldDescriptor& old_field = *old_message.field(i);
      const google::protobuf::FieldDescriptor* field =
          message->FindFieldByNumber(old_field.number());
      const std::string what = old_message.full_name() + " field " +
                               std::to_string(old_field.number()) + " (" + TypeOf(old_field) + " " +
                               old_field.name() + ")";
      if (field == nullptr) {
        removed.push_back(what + ": gone");
      } else if (field->name() != old_field.name() || TypeOf(*field) != TypeOf(old_field)) {
        removed.push_back(what + ": now " + TypeOf(*field) + " " + field->name());
      }
    }
  }
  for (int i = 0; i < old_file.enum_type_count(); ++i) {
    const google::protobuf::EnumDescriptor& old_enum = *old_file.enum_type(i);
    const google::protobuf::EnumDescriptor* e = now.FindEnumTypeByName(old_enum.full_name());
    for (int v = 0; v < old_enum.value_count(); ++v) {
      const google::protobuf::EnumValueDescriptor* value =
          e == nullptr ? nullptr : e->FindValueByNumber(old_enum.value(v)->number());
      if (value == nullptr || value->name() != old_enum.value(v)->name()) {
        removed.push_back("enum value " + old_enum.value(v)->full_name());
      }
    }
  }
  for (int i = 0; i < old_file.service_count(); ++i) {
    const google::protobuf::ServiceDescriptor& old_service = *old_file.service(i);
    const google::protobuf::ServiceDescriptor* service =
        now.FindServiceByName(old_service.full_name());
    for (int k = 0; k < old_service.method_count(); ++k) {
      const google::protobuf::MethodDescriptor& old_method = *old_service.method(k);
      const google::protobuf::MethodDescriptor* method =
          service == nullptr ? nullptr : service->FindMethodByName(old_method.name());
      if (method == nullptr ||
          method->input_type()->full_name() != old_method.input_type()->full_name() ||
          method->output_type()->full_name() != old_method.output_type()->full_name() ||
          method->client_streaming() != old_method.client_streaming() ||
          method->server_streaming() != old_method.server_streaming()) {
        removed.push_back("method " + old_method.full_name());
      }
    }
  }
}

// Engine-free; tagged [sqlite] so that it runs once.
TEST_CASE("upgrade: today's API has every message, field, value and method of each release",
          "[sqlite]") {
  const auto now = ApiOf("current");
  for (const char* version : {"0.1", "0.2", "0.3", "0.4", "0.5"}) {
    const auto old = ApiOf(version);
    std::vector<std::string> removed;
    int files = 0;
    for (const char* name :
         {"emotion/v1/types.proto", "emotion/v1/accounts.proto", "emotion/v1/routines.proto",
          "emotion/v1/sessions.proto", "emotion/v1/history.proto", "emotion/v1/agent.proto"}) {
      const google::protobuf::FileDescriptor* file = old->FindFileByName(name);
      if (file == nullptr) continue;  // agent.proto came in 0.3
      ++files;
      FindRemoved(*file, *now, removed);
    }
    INFO("version " << version << "\n" << Joined(removed));
    CHECK(files >= 5);
    CHECK(removed.empty());
  }
}

TEST_CASE("upgrade: the API comparison finds a field renumbered, a method gone and a value renamed",
          "[sqlite]") {
  const auto now = ApiOf("current");
  google::protobuf::FileDescriptorSet set;
  REQUIRE(set.ParseFromString(ReadFile(kFixtures + "0.5/api.pb")));
  for (google::protobuf::FileDescriptorProto& file : *set.mutable_file()) {
    for (google::protobuf::DescriptorProto& m : *file.mutable_message_type()) {
      if (m.name() == "PoseFrame") m.mutable_field(1)->set_number(9);
    }
    for (google::protobuf::EnumDescriptorProto& e : *file.mutable_enum_type()) {
      if (e.name() == "Role") e.mutable_value(1)->set_name("ROLE_PATIENT");
    }
    for (google::protobuf::ServiceDescriptorProto& service : *file.mutable_service()) {
      if (service.name() == "History") service.mutable_method(0)->set_name("ListAllSessions");
    }
  }
  google::protobuf::DescriptorPool changed;
  std::vector<std::string> removed;
  for (const google::protobuf::FileDescriptorProto& file : set.file())
    REQUIRE(changed.BuildFile(file) != nullptr);
  for (const google::protobuf::FileDescriptorProto& file : set.file()) {
    FindRemoved(*changed.FindFileByName(file.name()), *now, removed);
  }
  INFO(Joined(removed));
  REQUIRE(removed.size() == 3);
  CHECK(removed[0].find("emotion.v1.PoseFrame field 9") != std::string::npos);
}

// pg_restore of the PostgreSQL the tests run against (tests/support/postgres.sh finds it so).
std::string PgRestore() {
  for (const auto& version : std::filesystem::directory_iterator("/usr/lib/postgresql")) {
    const std::filesystem::path tool = version.path() / "bin" / "pg_restore";
    if (std::filesystem::exists(tool)) return tool.string();
  }
  return "";
}

TEST_CASE("upgrade: the 0.5 PostgreSQL backup, restored, serves what 0.5 served", "[postgres]") {
  TempDir dir;
  TestDatabase db(dir);
  const std::string pg_restore = PgRestore();
  REQUIRE_FALSE(pg_restore.empty());
  const std::string dump = dir.file("emotion.dump");
  Unpack("0.5-postgresql/emotion.dump", dump);
  // As docs/operations.md restores a backup: into a new database, without the old owner.
  const std::string restore = pg_restore +
                              " --no-owner --no-privileges --exit-on-error --dbname='" +
                              db.target() + "' '" + dump + "'";
  REQUIRE(std::system(restore.c_str()) == 0);
  const std::vector<SnapshotBlock> expected = Expected("0.5-postgresql");
  const std::vector<std::string> differences = ServeAndCompare(db.target(), expected);
  INFO(Joined(differences));
  CHECK(differences.empty());
  CHECK(SchemaVersionOf(db.target()) ==
        static_cast<int>(storage::BuiltinMigrations(storage::Engine::kPostgres).size()));
}

}  // namespace
}  // namespace emotion::testing
