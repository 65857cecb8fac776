#include "upgrade_snapshot.h"

#include <google/protobuf/text_format.h>
#include <google/protobuf/util/message_differencer.h>
#include <sodium.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <map>

#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "emotion/v1/accounts.grpc.pb.h"
#include "emotion/v1/history.grpc.pb.h"
#include "emotion/v1/routines.grpc.pb.h"

namespace emotion::testing {

namespace {

using google::protobuf::Message;

std::unique_ptr<grpc::ClientContext> Context(const std::string& token) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  if (!token.empty()) ctx->AddMetadata("authorization", "Bearer " + token);
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  return ctx;
}

std::string Text(const Message& m) {
  std::string out;
  google::protobuf::TextFormat::PrintToString(m, &out);
  return out;
}

// A refused call is part of what the server serves: its code is kept, its wording is not.
std::string Refusal(const grpc::Status& s) {
  return "refused " + std::to_string(s.error_code()) + "\n";
}

std::string Hex(const unsigned char* bytes, std::size_t n) {
  std::string out;
  char two[3];
  for (std::size_t i = 0; i < n; ++i) {
    std::snprintf(two, sizeof two, "%02x", bytes[i]);
    out += two;
  }
  return out;
}

// Frames as lines of their values, hashed, with their count and ends in the clear.
class FrameDigest {
 public:
  FrameDigest() { crypto_hash_sha256_init(&state_); }
  void Add(std::uint64_t sequence, double time_s, std::uint32_t milestone, const float* wxyz,
           std::size_t quaternions) {
    char line[64];
    std::string row;
    std::snprintf(line, sizeof line, "%llu %.9g %u", static_cast<unsigned long long>(sequence),
                  time_s, milestone);
    row += line;
    for (std::size_t i = 0; i < 4 * quaternions; ++i) {
      std::snprintf(line, sizeof line, " %.7g", static_cast<double>(wxyz[i]));
      row += line;
    }
    row += '\n';
    crypto_hash_sha256_update(&state_, reinterpret_cast<const unsigned char*>(row.data()),
                              row.size());
    if (count_ == 0) first_ = row;
    last_ = row;
    ++count_;
  }
  std::string Lines() {
    unsigned char hash[crypto_hash_sha256_BYTES];
    crypto_hash_sha256_final(&state_, hash);
    auto head = [](const std::string& row) {
      return row.substr(0, row.find(' ', row.find(' ') + 1));
    };
    return "frames " + std::to_string(count_) + "\nfirst " + head(first_) + "\nlast " +
           head(last_) + "\nsha256 " + Hex(hash, sizeof hash) + "\n";
  }

 private:
  crypto_hash_sha256_state state_;
  std::size_t count_ = 0;
  std::string first_, last_;
};

std::string TakeFileDigest(const std::string& bytes) {
  auto take = DecodeTake(bytes);
  if (!take.ok()) return "undecodable " + take.status().message() + "\n";
  const TakeInfo& info = take->info;
  // Not recorded_at: up to 0.5 it was the time of the export, since then the session's start.
  std::string out = "routine " + info.routine + "\nrate_hz " + std::to_string(info.rate_hz) +
                    "\nplayer " + info.player + "\nsource " + info.source + "\nskipped";
  for (std::uint32_t k : info.skipped_milestones) out += " " + std::to_string(k);
  out += "\ngate records " + std::to_string(info.gate.size()) + "\n";
  FrameDigest digest;
  std::uint64_t sequence = 0;
  for (const Frame& f : take->frames) {
    float wxyz[4 * kSegmentCount];
    for (std::size_t s = 0; s < kSegmentCount; ++s) {
      const Quat& q = f.pose[s];
      wxyz[4 * s] = static_cast<float>(q.w);
      wxyz[4 * s + 1] = static_cast<float>(q.x);
      wxyz[4 * s + 2] = static_cast<float>(q.y);
      wxyz[4 * s + 3] = static_cast<float>(q.z);
    }
    digest.Add(++sequence, f.time_s, f.milestone, wxyz, kSegmentCount);
  }
  return out + digest.Lines();
}

class Reader {
 public:
  Reader(const std::shared_ptr<grpc::Channel>& channel, std::string password)
      : accounts_(v1::Accounts::NewStub(channel)),
        history_(v1::History::NewStub(channel)),
        routines_(v1::Routines::NewStub(channel)),
        password_(std::move(password)) {}

  Result<std::string> Login(const std::string& name) {
    v1::LoginRequest req;
    req.set_name(name);
    req.set_password(password_);
    v1::LoginResponse resp;
    const grpc::Status s = accounts_->Login(Context("").get(), req, &resp);
    if (!s.ok()) return Status::FailedPrecondition("log-in as " + name + ": " + s.error_message());
    return resp.token();
  }

  // Calls `call` and adds its reply as a block (or the refusal); true when it succeeded.
  template <typename Reply>
  bool Add(const std::string& title,
           const std::function<grpc::Status(grpc::ClientContext*, Reply*)>& call,
           const std::string& token, Reply* reply) {
    const grpc::Status s = call(Context(token).get(), reply);
    blocks_.push_back({title, s.ok() ? Text(*reply) : Refusal(s)});
    return s.ok();
  }

  Status Read(const std::string& admin_name) {
    auto admin = Login(admin_name);
    if (!admin.ok()) return admin.status();
    v1::ListAccountsResponse all;
    if (!Add<v1::ListAccountsResponse>(
            "accounts",
            [&](grpc::ClientContext* c, v1::ListAccountsResponse* r) {
              return accounts_->ListAccounts(c, v1::ListAccountsRequest(), r);
            },
            *admin, &all)) {
      return Status::FailedPrecondition("the admin may not list the accounts");
    }
    std::map<std::int64_t, std::string> therapist_of;  // patient id -> their therapist's token
    for (const v1::Account& a : all.accounts()) {
      auto token = Login(a.name());
      if (!token.ok()) return token.status();
      v1::Account me;
      Add<v1::Account>(
          "whoami " + a.name(),
          [&](grpc::ClientContext* c, v1::Account* r) {
            return accounts_->WhoAmI(c, v1::WhoAmIRequest(), r);
          },
          *token, &me);
      if (a.role() != v1::ROLE_THERAPIST) continue;
      v1::ListAccountsResponse patients;
      Add<v1::ListAccountsResponse>(
          "patients of " + a.name(),
          [&](grpc::ClientContext* c, v1::ListAccountsResponse* r) {
            return accounts_->ListAccounts(c, v1::ListAccountsRequest(), r);
          },
          *token, &patients);
      for (const v1::Account& p : patients.accounts()) therapist_of.emplace(p.id(), *token);
    }
    for (const v1::Account& a : all.accounts()) {
      if (a.role() != v1::ROLE_PLAYER) continue;
      const auto found = therapist_of.find(a.id());
      ReadPatient(a, found == therapist_of.end() ? *admin : found->second);
    }
    ReadRoutines(*admin);
    return Status::Ok();
  }

  std::vector<SnapshotBlock> TakeBlocks() { return std::move(blocks_); }

 private:
  void ReadPatient(const v1::Account& patient, const std::string& token) {
    v1::ListSessionsRequest list;
    list.set_patient_id(patient.id());
    v1::ListSessionsResponse sessions;
    Add<v1::ListSessionsResponse>(
        "sessions " + patient.name(),
        [&](grpc::ClientContext* c, v1::ListSessionsResponse* r) {
          return history_->ListSessions(c, list, r);
        },
        token, &sessions);
    v1::GetProgressRequest progress_req;
    progress_req.set_patient_id(patient.id());
    v1::GetProgressResponse progress;
    Add<v1::GetProgressResponse>(
        "progress " + patient.name(),
        [&](grpc::ClientContext* c, v1::GetProgressResponse* r) {
          return history_->GetProgress(c, progress_req, r);
        },
        token, &progress);
    v1::ListRoutinesRequest assigned_req;
    assigned_req.set_patient_id(patient.id());
    v1::ListRoutinesResponse assigned;
    const grpc::Status s = routines_->ListRoutines(Context(token).get(), assigned_req, &assigned);
    std::string ids;
    for (const v1::Routine& r : assigned.routines()) ids += r.id() + "\n";
    blocks_.push_back({"assigned " + patient.name(), s.ok() ? ids : Refusal(s)});
    for (const v1::Session& session : sessions.sessions()) ReadSession(session.id(), token);
  }

  void ReadSession(std::int64_t id, const std::string& token) {
    const std::string n = std::to_string(id);
    v1::GetSessionRequest req;
    req.set_session_id(id);
    v1::Session session;
    Add<v1::Session>(
        "session " + n,
        [&](grpc::ClientContext* c, v1::Session* r) { return history_->GetSession(c, req, r); },
        token, &session);
    v1::FeedbackResponse feedback;
    Add<v1::FeedbackResponse>(
        "feedback " + n,
        [&](grpc::ClientContext* c, v1::FeedbackResponse* r) {
          return history_->GetFeedback(c, req, r);
        },
        token, &feedback);
    FrameDigest digest;
    v1::GetTakeRequest page;
    page.set_session_id(id);
    std::string take = "";
    for (;;) {
      v1::GetTakeResponse resp;
      const grpc::Status s = history_->GetTake(Context(token).get(), page, &resp);
      if (!s.ok()) {
        take = Refusal(s);
        break;
      }
      for (const v1::TakeFrame& t : resp.frames()) {
        float wxyz[4 * kSegmentCount] = {};
        const int n_segments =
            std::min<int>(t.frame().segments_size(), static_cast<int>(kSegmentCount));
        for (int s_i = 0; s_i < n_segments; ++s_i) {
          const v1::Quaternion& q = t.frame().segments(s_i);
          wxyz[4 * s_i] = q.w();
          wxyz[4 * s_i + 1] = q.x();
          wxyz[4 * s_i + 2] = q.y();
          wxyz[4 * s_i + 3] = q.z();
        }
        digest.Add(t.frame().sequence(), t.frame().sensor_time_s(), t.milestone(), wxyz,
                   kSegmentCount);
      }
      if (resp.next_after_sequence() == 0) break;
      page.set_after_sequence(resp.next_after_sequence());
    }
    blocks_.push_back({"take " + n, take.empty() ? digest.Lines() : take});
    v1::ExportTakeRequest export_req;
    export_req.set_session_id(id);
    export_req.set_format("take");
    v1::ExportTakeResponse exported;
    const grpc::Status s = history_->ExportTake(Context(token).get(), export_req, &exported);
    blocks_.push_back({"export " + n, s.ok() ? TakeFileDigest(exported.content()) : Refusal(s)});
  }

  // The routines a server stores; the built-in ones come with the program, not the database.
  void ReadRoutines(const std::string& token) {
    v1::ListRoutinesResponse all;
    if (!routines_->ListRoutines(Context(token).get(), v1::ListRoutinesRequest(), &all).ok())
      return;
    const std::vector<std::string> builtin = BuiltinRoutineIds();
    for (const v1::Routine& listed : all.routines()) {
      if (std::find(builtin.begin(), builtin.end(), listed.id()) != builtin.end()) continue;
      v1::GetRoutineRequest req;
      req.set_id(listed.id());
      v1::Routine routine;
      const grpc::Status s = routines_->GetRoutine(Context(token).get(), req, &routine);
      if (!s.ok()) {
        blocks_.push_back({"routine " + listed.id(), Refusal(s)});
        continue;
      }
      blocks_.push_back(
          {"routine expert take " + listed.id(), TakeFileDigest(routine.expert_take())});
      routine.clear_expert_take();
      blocks_.push_back({"routine " + listed.id(), Text(routine)});
    }
  }

  std::unique_ptr<v1::Accounts::Stub> accounts_;
  std::unique_ptr<v1::History::Stub> history_;
  std::unique_ptr<v1::Routines::Stub> routines_;
  std::string password_;
  std::vector<SnapshotBlock> blocks_;
};

// The reply type of a block by its title's first word; none for a digest or a refusal.
const Message* BlockType(const SnapshotBlock& block) {
  if (block.body.rfind("refused ", 0) == 0) return nullptr;
  const std::string kind = block.title.substr(0, block.title.find(' '));
  if (kind == "accounts" || kind == "patients")
    return &v1::ListAccountsResponse::default_instance();
  if (kind == "whoami") return &v1::Account::default_instance();
  if (kind == "sessions") return &v1::ListSessionsResponse::default_instance();
  if (kind == "progress") return &v1::GetProgressResponse::default_instance();
  if (kind == "session") return &v1::Session::default_instance();
  if (kind == "feedback") return &v1::FeedbackResponse::default_instance();
  if (kind == "routine" && block.title.rfind("routine expert take ", 0) != 0) {
    return &v1::Routine::default_instance();
  }
  return nullptr;
}

}  // namespace

Result<std::vector<SnapshotBlock>> TakeSnapshot(const std::shared_ptr<grpc::Channel>& channel,
                                                const std::string& admin_name,
                                                const std::string& password) {
  if (sodium_init() < 0) return Status::FailedPrecondition("libsodium did not start");
  Reader reader(channel, password);
  if (Status s = reader.Read(admin_name); !s.ok()) return s;
  return reader.TakeBlocks();
}

std::string PrintSnapshot(const std::vector<SnapshotBlock>& blocks) {
  std::string out;
  for (const SnapshotBlock& b : blocks) out += "### " + b.title + "\n" + b.body;
  return out;
}

Result<std::vector<SnapshotBlock>> ParseSnapshot(std::string_view text) {
  std::vector<SnapshotBlock> blocks;
  std::size_t at = 0;
  int line_number = 0;
  while (at < text.size()) {
    const std::size_t end = std::min(text.find('\n', at), text.size());
    const std::string_view line = text.substr(at, end - at);
    ++line_number;
    if (line.rfind("### ", 0) == 0) {
      blocks.push_back({std::string(line.substr(4)), ""});
    } else if (blocks.empty()) {
      return Status::InvalidArgument("snapshot line " + std::to_string(line_number) +
                                     ": text before the first '### ' title");
    } else {
      blocks.back().body.append(line).append("\n");
    }
    at = end + 1;
  }
  return blocks;
}

std::vector<std::string> CompareSnapshots(const std::vector<SnapshotBlock>& expected,
                                          const std::vector<SnapshotBlock>& actual) {
  std::map<std::string, const SnapshotBlock*> by_title;
  for (const SnapshotBlock& b : actual) by_title.emplace(b.title, &b);
  std::vector<std::string> differences;
  for (const SnapshotBlock& want : expected) {
    const auto found = by_title.find(want.title);
    if (found == by_title.end()) {
      differences.push_back(want.title + ": missing");
      continue;
    }
    const SnapshotBlock& got = *found->second;
    const Message* type = BlockType(want);
    if (type == nullptr || BlockType(got) == nullptr) {
      if (want.body != got.body)
        differences.push_back(want.title + ": was\n" + want.body + "now\n" + got.body);
      continue;
    }
    std::unique_ptr<Message> old_reply(type->New()), new_reply(type->New());
    if (!google::protobuf::TextFormat::ParseFromString(want.body, old_reply.get()) ||
        !google::protobuf::TextFormat::ParseFromString(got.body, new_reply.get())) {
      differences.push_back(want.title + ": not protobuf text");
      continue;
    }
    google::protobuf::util::MessageDifferencer differ;
    differ.set_scope(google::protobuf::util::MessageDifferencer::PARTIAL);
    std::string report;
    differ.ReportDifferencesToString(&report);
    if (!differ.Compare(*old_reply, *new_reply)) differences.push_back(want.title + ": " + report);
  }
  return differences;
}

}  // namespace emotion::testing
