// What a server serves from its database, read through the API the way a therapist and an admin
// read it, as text that a later server's reading can be compared with (tests/data/upgrades/).
//
// The fixture of each released version holds the snapshot its own server gave of its database
// (taken by the upgrade_snapshot program against that version's emotion-server); the upgrade test
// takes the same snapshot from the current server on a copy of that database and compares. The
// blocks hold the replies as protobuf text, except the frames of a take, which are a digest.
#pragma once

#include <google/protobuf/message.h>
#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "emotion/status.h"

namespace emotion::testing {

struct SnapshotBlock {
  std::string title;  // "accounts", "session 3", "take 3", ...
  std::string body;   // protobuf text, or the digest's lines
};

// Every account logs in with `password` (the fixtures give them all one). Read: the admin's
// account list; each account's WhoAmI; each therapist's patients; each patient's sessions,
// progress and assigned routines as their therapist sees them; each session, its feedback, its
// take's frames and its export as a take file; every stored routine that is not built in.
Result<std::vector<SnapshotBlock>> TakeSnapshot(const std::shared_ptr<grpc::Channel>& channel,
                                                const std::string& admin_name,
                                                const std::string& password);

std::string PrintSnapshot(const std::vector<SnapshotBlock>& blocks);
Result<std::vector<SnapshotBlock>> ParseSnapshot(std::string_view text);

// The differences between `expected` (an older server's snapshot) and `actual`, one line each;
// empty when they agree. In the blocks of protobuf text only the fields set in `expected` are
// compared: a field that a later version added is not there. Blocks are matched by title.
std::vector<std::string> CompareSnapshots(const std::vector<SnapshotBlock>& expected,
                                          const std::vector<SnapshotBlock>& actual);

}  // namespace emotion::testing
