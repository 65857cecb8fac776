// A patient's home programme as the server answers for it (docs/programme.md): the current
// prescription, today in the patient's own time zone, the adherence figures of the rules
// (emotion/programme.h) over the live sessions stored, each routine's next gate, and the gate a
// new session is prescribed. Reads the store's clock; domain values only.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "emotion/programme.h"
#include "server/store/store.h"

namespace emotion::server {

// An IANA time zone name the server can load ("Europe/Amsterdam"; empty is UTC), or what is
// wrong with it, named as `field`.
ApiStatus CheckTimeZone(const std::string& time_zone, const std::string& field);

// What a routine of the current version asks of its next session.
struct RoutineNext {
  std::string routine_id;
  double tolerance_deg = 0;  // the progression over `sessions` applied to the starting tolerance
  double hold_s = 0;
  int sessions = 0;  // finished or ended under this version
};

struct ProgrammeView {
  std::optional<PrescriptionRecord> current;
  Day today{};
  bool in_programme = false;
  Adherence adherence;  // all zero but the percentages (100) without a prescription
  std::vector<RoutineNext> routines;
  static constexpr int kChartWeeks = 8;
  std::vector<WeekTally> weeks;  // the last kChartWeeks, oldest first
  // The last kRecent live sessions, newest first, with the day each counts for.
  static constexpr std::size_t kRecent = 20;
  std::vector<SessionOutcome> recent;
  std::vector<Day> recent_days;
};

// The patient's programme today.
ApiResult<ProgrammeView> ViewProgramme(Store& store, std::int64_t patient_id);

// The gate a new live session of `routine_id` runs with: the current version and the routine's
// next tolerance and hold when the routine is prescribed, else nothing (the routine's own).
ApiResult<PrescribedGate> PrescribedGateFor(Store& store, std::int64_t patient_id,
                                            const std::string& routine_id);

}  // namespace emotion::server
