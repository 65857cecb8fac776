-- Schema version 7: the home programme (docs/programme.md). A prescription is kept in versions
-- that never change: a therapist's change is the next version. Each live session records the
-- version it ran under and the gate it ran with, and the patient's rating of it.

-- One version of a patient's prescription. How often: times_per_week sessions on any days, or
-- the days of the week in `days` (bit 0 Monday to bit 6 Sunday); exactly one is set. Days are
-- ISO 8601 dates in the patient's time zone (an IANA name).
CREATE TABLE prescriptions (
  patient_id     INTEGER NOT NULL REFERENCES accounts(id) ON DELETE CASCADE,
  version        INTEGER NOT NULL CHECK (version >= 1),
  times_per_week INTEGER NOT NULL CHECK (times_per_week BETWEEN 0 AND 14),
  days           INTEGER NOT NULL CHECK (days BETWEEN 0 AND 127),
  from_day       TEXT    NOT NULL CHECK (length(from_day) = 10),
  until_day      TEXT    NOT NULL CHECK (length(until_day) = 10),
  time_zone      TEXT    NOT NULL,
  note           TEXT    NOT NULL DEFAULT '',
  created_by     INTEGER REFERENCES accounts(id) ON DELETE SET NULL,
  created_unix   INTEGER NOT NULL,
  PRIMARY KEY (patient_id, version),
  CHECK ((times_per_week = 0) <> (days = 0))
);

-- The routines of a version, in the order prescribed, with the gate for this patient and its
-- progression (docs/programme.md, "Progression").
CREATE TABLE prescription_routines (
  patient_id        INTEGER NOT NULL,
  version           INTEGER NOT NULL,
  position          INTEGER NOT NULL CHECK (position BETWEEN 0 AND 19),
  routine_id        TEXT    NOT NULL REFERENCES routines(id),
  tolerance_deg     REAL    NOT NULL CHECK (tolerance_deg > 0 AND tolerance_deg <= 90),
  hold_s            REAL    NOT NULL CHECK (hold_s >= 0 AND hold_s <= 60),
  progression       INTEGER NOT NULL CHECK (progression IN (0, 1)),
  step_deg          REAL    NOT NULL,
  tighten_after     INTEGER NOT NULL,
  tighten_above     REAL    NOT NULL,
  loosen_after      INTEGER NOT NULL,
  loosen_below      REAL    NOT NULL,
  min_tolerance_deg REAL    NOT NULL,
  max_tolerance_deg REAL    NOT NULL,
  PRIMARY KEY (patient_id, version, position),
  UNIQUE (patient_id, version, routine_id),
  FOREIGN KEY (patient_id, version) REFERENCES prescriptions(patient_id, version) ON DELETE CASCADE
);

-- The version a live session ran under (0: none) and the gate it ran with (NULL: the routine's
-- own tolerance and hold).
ALTER TABLE sessions ADD COLUMN prescription_version INTEGER NOT NULL DEFAULT 0
  CHECK (prescription_version >= 0);
ALTER TABLE sessions ADD COLUMN gate_tolerance_deg REAL
  CHECK (gate_tolerance_deg IS NULL OR (gate_tolerance_deg > 0 AND gate_tolerance_deg <= 90));
ALTER TABLE sessions ADD COLUMN gate_hold_s REAL
  CHECK (gate_hold_s IS NULL OR (gate_hold_s >= 0 AND gate_hold_s <= 60));

-- How hard a session felt (Borg CR10) and how much it hurt (0 to 10), by the patient.
CREATE TABLE session_ratings (
  session_id INTEGER PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
  exertion   INTEGER NOT NULL CHECK (exertion BETWEEN 0 AND 10),
  pain       INTEGER NOT NULL CHECK (pain BETWEEN 0 AND 10),
  rated_by   INTEGER REFERENCES accounts(id) ON DELETE SET NULL,
  rated_unix INTEGER NOT NULL
);
