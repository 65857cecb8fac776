-- Schema version 7: the home programme (docs/programme.md). A prescription is kept in versions
-- that never change: a therapist's change is the next version. Each live session records the
-- version it ran under and the gate it ran with, and the patient's rating of it.

-- One version of a patient's prescription. How often: times_per_week sessions on any days, or
-- the days of the week in `days` (bit 0 Monday to bit 6 Sunday); exactly one is set. Days are
-- ISO 8601 dates in the patient's time zone (an IANA name).
CREATE TABLE prescriptions (
  patient_id     BIGINT NOT NULL REFERENCES accounts(id) ON DELETE CASCADE,
  version        BIGINT NOT NULL CHECK (version >= 1),
  times_per_week BIGINT NOT NULL CHECK (times_per_week BETWEEN 0 AND 14),
  days           BIGINT NOT NULL CHECK (days BETWEEN 0 AND 127),
  from_day       TEXT NOT NULL CHECK (length(from_day) = 10),
  until_day      TEXT NOT NULL CHECK (length(until_day) = 10),
  time_zone      TEXT NOT NULL,
  note           TEXT NOT NULL DEFAULT '',
  created_by     BIGINT REFERENCES accounts(id) ON DELETE SET NULL,
  created_unix   BIGINT NOT NULL,
  PRIMARY KEY (patient_id, version),
  CHECK ((times_per_week = 0) <> (days = 0))
);

-- The routines of a version, in the order prescribed, with the gate for this patient and its
-- progression (docs/programme.md, "Progression").
CREATE TABLE prescription_routines (
  patient_id        BIGINT NOT NULL,
  version           BIGINT NOT NULL,
  position          BIGINT NOT NULL CHECK (position BETWEEN 0 AND 19),
  routine_id        TEXT NOT NULL REFERENCES routines(id),
  tolerance_deg     DOUBLE PRECISION NOT NULL CHECK (tolerance_deg > 0 AND tolerance_deg <= 90),
  hold_s            DOUBLE PRECISION NOT NULL CHECK (hold_s >= 0 AND hold_s <= 60),
  progression       BIGINT NOT NULL CHECK (progression IN (0, 1)),
  step_deg          DOUBLE PRECISION NOT NULL,
  tighten_after     BIGINT NOT NULL,
  tighten_above     DOUBLE PRECISION NOT NULL,
  loosen_after      BIGINT NOT NULL,
  loosen_below      DOUBLE PRECISION NOT NULL,
  min_tolerance_deg DOUBLE PRECISION NOT NULL,
  max_tolerance_deg DOUBLE PRECISION NOT NULL,
  PRIMARY KEY (patient_id, version, position),
  UNIQUE (patient_id, version, routine_id),
  FOREIGN KEY (patient_id, version) REFERENCES prescriptions(patient_id, version) ON DELETE CASCADE
);

-- The version a live session ran under (0: none) and the gate it ran with (NULL: the routine's
-- own tolerance and hold).
ALTER TABLE sessions ADD COLUMN prescription_version BIGINT NOT NULL DEFAULT 0
  CHECK (prescription_version >= 0);
ALTER TABLE sessions ADD COLUMN gate_tolerance_deg DOUBLE PRECISION
  CHECK (gate_tolerance_deg IS NULL OR (gate_tolerance_deg > 0 AND gate_tolerance_deg <= 90));
ALTER TABLE sessions ADD COLUMN gate_hold_s DOUBLE PRECISION
  CHECK (gate_hold_s IS NULL OR (gate_hold_s >= 0 AND gate_hold_s <= 60));

-- How hard a session felt (Borg CR10) and how much it hurt (0 to 10), by the patient.
CREATE TABLE session_ratings (
  session_id BIGINT PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
  exertion   BIGINT NOT NULL CHECK (exertion BETWEEN 0 AND 10),
  pain       BIGINT NOT NULL CHECK (pain BETWEEN 0 AND 10),
  rated_by   BIGINT REFERENCES accounts(id) ON DELETE SET NULL,
  rated_unix BIGINT NOT NULL
);
