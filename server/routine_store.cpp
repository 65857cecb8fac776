#include "routine_store.h"

#include "account_store.h"
#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "storage/pool.h"

namespace emotion::server {

using storage::Statement;

namespace {

// Inserts the routine unless one with its id exists: whether it did.
ApiResult<bool> InsertRoutine(storage::Database& db, const RoutineRecord& routine,
                              std::optional<std::int64_t> uploaded_by, std::int64_t now) {
  auto st = db.Prepare(
      "INSERT INTO routines (id, title, source_text, expert_take, uploaded_by, created_unix) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6) ON CONFLICT (id) DO NOTHING RETURNING 1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, std::string_view(routine.id))
      .Bind(2, std::string_view(routine.title))
      .Bind(3, std::string_view(routine.source_text))
      .BindBlob(4, routine.expert_take)
      .Bind(6, now);
  if (uploaded_by) {
    st->Bind(5, *uploaded_by);
  } else {
    st->BindNull(5);
  }
  // RETURNING 1: the id is text, and InsertReturning reads a number.
  auto inserted = InsertReturning(*st);
  if (!inserted.ok()) return inserted.status();
  return inserted->has_value();
}

}  // namespace

ApiStatus RoutineStore::SeedBuiltins() {
  auto db = pool_.Acquire();
  for (const std::string& id : BuiltinRoutineIds()) {
    auto exists = db->Prepare("SELECT 1 FROM routines WHERE id = ?1");
    if (!exists.ok()) return Db(exists.status());
    exists->Bind(1, std::string_view(id));
    auto row = HasRow(*exists);
    if (!row.ok()) return row.status();
    if (*row) continue;
    auto routine = BuiltinRoutine(id);
    if (!routine.ok()) {
      return ApiStatus::Internal("built-in routine " + id + ": " + routine.status().message());
    }
    const RoutineRecord record{id, routine->title, std::string(BuiltinRoutineText(id)),
                               EncodeTake(MakeExpertTake(*routine))};
    // Another replica starting at the same time may have put it in first: that is as good.
    auto inserted = InsertRoutine(*db, record, std::nullopt, clock_());
    if (!inserted.ok()) return inserted.status();
  }
  return ApiStatus::Ok();
}

ApiResult<std::vector<RoutineRecord>> RoutineStore::ListRoutines(
    std::optional<std::int64_t> patient_id) {
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "SELECT id, title FROM routines r WHERE CAST(?1 AS BIGINT) = 0 OR EXISTS (SELECT 1 FROM "
      "routine_assignments ra WHERE ra.routine_id = r.id AND ra.patient_id = ?1) ORDER BY id");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id.value_or(0));
  std::vector<RoutineRecord> out;
  ApiStatus s = ForEachRow(*st, [&](const Statement& row) -> ApiStatus {
    out.push_back({row.ColumnText(0), row.ColumnText(1), "", ""});
    return ApiStatus::Ok();
  });
  if (!s.ok()) return s;
  return out;
}

ApiResult<RoutineRecord> RoutineStore::GetRoutine(const std::string& id) {
  if (ApiStatus s = NoNul(id, "routine id"); !s.ok()) return s;
  auto db = pool_.Acquire();
  auto st = db->Prepare("SELECT id, title, source_text, expert_take FROM routines WHERE id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, std::string_view(id));
  auto row = HasRow(*st);
  if (!row.ok()) return row.status();
  if (!*row) return ApiStatus::NotFound("routine '" + id + "' not found");
  return RoutineRecord{st->ColumnText(0), st->ColumnText(1), st->ColumnText(2), st->ColumnBlob(3)};
}

ApiStatus RoutineStore::CheckExists(const std::string& id) {
  if (ApiStatus s = NoNul(id, "routine id"); !s.ok()) return s;
  auto db = pool_.Acquire();
  auto st = db->Prepare("SELECT 1 FROM routines WHERE id = ?1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, std::string_view(id));
  auto row = HasRow(*st);
  if (!row.ok()) return row.status();
  if (!*row) return ApiStatus::NotFound("routine '" + id + "' not found");
  return ApiStatus::Ok();
}

ApiStatus RoutineStore::AddRoutine(const RoutineRecord& routine,
                                   std::optional<std::int64_t> uploaded_by) {
  for (const auto& [text, what] : {std::pair{&routine.id, "routine id"},
                                   std::pair{&routine.title, "routine title"},
                                   std::pair{&routine.source_text, "routine file"}}) {
    if (ApiStatus s = NoNul(*text, what); !s.ok()) return s;
  }
  auto db = pool_.Acquire();
  auto inserted = InsertRoutine(*db, routine, uploaded_by, clock_());
  if (!inserted.ok()) return inserted.status();
  if (!*inserted) {
    return ApiStatus::AlreadyExists("a routine with id '" + routine.id +
                                    "' exists already; give the new one another id");
  }
  return ApiStatus::Ok();
}

ApiStatus RoutineStore::AssignRoutine(std::int64_t patient_id, const std::string& routine_id,
                                      std::int64_t assigned_by) {
  auto patient = accounts_.GetAccount(patient_id);
  if (!patient.ok()) return patient.status();
  if (patient->role != Role::kPlayer) {
    return ApiStatus::InvalidArgument("account " + patient->name + " is not a player");
  }
  if (ApiStatus s = CheckExists(routine_id); !s.ok()) return s;
  auto db = pool_.Acquire();
  auto st = db->Prepare(
      "INSERT INTO routine_assignments (patient_id, routine_id, assigned_by) "
      "VALUES (?1, ?2, ?3) ON CONFLICT DO NOTHING");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, patient_id).Bind(2, std::string_view(routine_id)).Bind(3, assigned_by);
  if (Status s = st->Run(); !s.ok()) return Db(s);
  return ApiStatus::Ok();
}

}  // namespace emotion::server
