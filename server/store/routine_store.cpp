#include "server/store/routine_store.h"

#include "emotion/routine.h"
#include "emotion/take_file.h"
#include "server/storage/pool.h"
#include "server/store/account_store.h"
#include "server/store/store_sql.h"

namespace emotion::server {

using storage::Statement;

ApiStatus RoutineStore::SeedBuiltins() {
  for (const std::string& id : BuiltinRoutineIds()) {
    auto routine = BuiltinRoutine(id);
    if (!routine.ok()) {
      return ApiStatus::Internal("built-in routine " + id + ": " + routine.status().message());
    }
    auto expert = BuiltinExpertTake(id);  // a recording, for a routine recorded from a person
    if (!expert.ok())
      return ApiStatus::Internal("built-in routine " + id + ": " + expert.status().message());
    const RoutineRecord record{id, routine->title, std::string(BuiltinRoutineText(id)),
                               EncodeTake(*expert)};
    // Another server starting at the same time may have put it in first: that is as good.
    const ApiStatus added = AddRoutine(record, std::nullopt);
    if (added.ok()) continue;
    if (added.code() != ApiCode::kAlreadyExists) return added;
    if (ApiStatus s = RefreshBuiltin(record); !s.ok()) return s;
  }
  return ApiStatus::Ok();
}

ApiStatus RoutineStore::RefreshBuiltin(const RoutineRecord& routine) {
  auto db = pool_.Acquire();
  // Only the row the program put in (uploaded_by NULL), and only when it differs: a server that
  // starts on its own database again writes nothing.
  auto st = db->Prepare(
      "UPDATE routines SET title = ?2, source_text = ?3, expert_take = ?4 WHERE id = ?1 AND "
      "uploaded_by IS NULL AND (title <> ?2 OR source_text <> ?3 OR expert_take <> ?4)");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, std::string_view(routine.id))
      .Bind(2, std::string_view(routine.title))
      .Bind(3, std::string_view(routine.source_text))
      .BindBlob(4, routine.expert_take);
  if (Status s = st->Run(); !s.ok()) return Db(s);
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
  return AllRows<RoutineRecord>(*st, [](const Statement& row) -> ApiResult<RoutineRecord> {
    return RoutineRecord{row.ColumnText(0), row.ColumnText(1), "", ""};
  });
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
  for (const auto& [text, what] :
       {std::pair{&routine.id, "routine id"}, std::pair{&routine.title, "routine title"},
        std::pair{&routine.source_text, "routine file"}}) {
    if (ApiStatus s = NoNul(*text, what); !s.ok()) return s;
  }
  auto db = pool_.Acquire();
  // Unless one with its id exists: the database decides, so two servers adding one id at once
  // get one routine and one refusal.
  auto st = db->Prepare(
      "INSERT INTO routines (id, title, source_text, expert_take, uploaded_by, created_unix) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6) ON CONFLICT (id) DO NOTHING RETURNING 1");
  if (!st.ok()) return Db(st.status());
  st->Bind(1, std::string_view(routine.id))
      .Bind(2, std::string_view(routine.title))
      .Bind(3, std::string_view(routine.source_text))
      .BindBlob(4, routine.expert_take)
      .Bind(6, clock_());
  if (uploaded_by) {
    st->Bind(5, *uploaded_by);
  } else {
    st->BindNull(5);
  }
  // RETURNING 1: the id is text, and InsertReturning reads a number.
  auto inserted = InsertReturning(*st);
  if (!inserted.ok()) return inserted.status();
  if (!inserted->has_value()) {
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
