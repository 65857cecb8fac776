-- E-Motion session server, SQLite schema version 1. Applied in one transaction with
-- `PRAGMA user_version = 1` (server/storage/migrations.cpp). Times are Unix seconds (UTC).

-- Everyone who logs in. role: 1 player, 2 therapist, 3 admin (emotion.v1.Role).
CREATE TABLE accounts (
  id            INTEGER PRIMARY KEY,
  name          TEXT    NOT NULL UNIQUE,
  role          INTEGER NOT NULL CHECK (role IN (1, 2, 3)),
  display_name  TEXT    NOT NULL DEFAULT '',
  password_hash TEXT    NOT NULL,            -- crypto_pwhash_str (Argon2id), with its parameters
  created_unix  INTEGER NOT NULL
);

-- Bearer tokens, stored as SHA-256 of the token so a copy of the file gives no log-ins.
CREATE TABLE tokens (
  hash         BLOB    PRIMARY KEY,
  account_id   INTEGER NOT NULL REFERENCES accounts(id) ON DELETE CASCADE,
  created_unix INTEGER NOT NULL,
  expires_unix INTEGER NOT NULL
);
CREATE INDEX tokens_by_account ON tokens(account_id);

-- Failed log-ins per account name (known or not), for the growing delay; cleared on success.
CREATE TABLE login_attempts (
  name              TEXT    PRIMARY KEY,
  failures          INTEGER NOT NULL,
  last_failure_unix INTEGER NOT NULL
);

-- Which therapist looks after which player.
CREATE TABLE therapist_patients (
  therapist_id INTEGER NOT NULL REFERENCES accounts(id) ON DELETE CASCADE,
  patient_id   INTEGER NOT NULL REFERENCES accounts(id) ON DELETE CASCADE,
  PRIMARY KEY (therapist_id, patient_id)
);
CREATE INDEX therapist_patients_by_patient ON therapist_patients(patient_id);

-- Routines: the routine file (docs/routine-format.md) and its expert take (binary take file).
CREATE TABLE routines (
  id           TEXT    PRIMARY KEY,
  title        TEXT    NOT NULL,
  source_text  TEXT    NOT NULL,
  expert_take  BLOB    NOT NULL,
  uploaded_by  INTEGER REFERENCES accounts(id) ON DELETE SET NULL,  -- NULL: built in
  created_unix INTEGER NOT NULL
);

CREATE TABLE routine_assignments (
  patient_id  INTEGER NOT NULL REFERENCES accounts(id) ON DELETE CASCADE,
  routine_id  TEXT    NOT NULL REFERENCES routines(id) ON DELETE CASCADE,
  assigned_by INTEGER REFERENCES accounts(id) ON DELETE SET NULL,
  PRIMARY KEY (patient_id, routine_id)
);

-- One performance. mode: emotion.v1.SessionMode; state: emotion.v1.SessionState.
CREATE TABLE sessions (
  id                   INTEGER PRIMARY KEY,
  patient_id           INTEGER NOT NULL REFERENCES accounts(id) ON DELETE CASCADE,
  routine_id           TEXT    NOT NULL REFERENCES routines(id),
  mode                 INTEGER NOT NULL CHECK (mode BETWEEN 1 AND 4),
  state                INTEGER NOT NULL CHECK (state BETWEEN 1 AND 4),
  started_by           INTEGER REFERENCES accounts(id) ON DELETE SET NULL,
  source_session_id    INTEGER REFERENCES sessions(id) ON DELETE SET NULL,  -- player playback
  started_unix         INTEGER NOT NULL,
  ended_unix           INTEGER NOT NULL DEFAULT 0,
  durable_sequence     INTEGER NOT NULL DEFAULT 0,   -- highest frame sequence stored
  frame_count          INTEGER NOT NULL DEFAULT 0,
  last_time_s          REAL    NOT NULL DEFAULT 0,   -- sensor time of that frame
  milestones_completed INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX sessions_by_patient ON sessions(patient_id, started_unix);

-- The player's take as it arrived: frames in chunks, each an EncodeFrameBlock (docs/take-format.md)
-- with the agent's sequence numbers beside it (little-endian uint64, one per frame).
CREATE TABLE take_chunks (
  session_id     INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  first_sequence INTEGER NOT NULL,
  last_sequence  INTEGER NOT NULL,
  frame_count    INTEGER NOT NULL,
  sequences      BLOB    NOT NULL,
  block          BLOB    NOT NULL,
  PRIMARY KEY (session_id, first_sequence)
);

-- The coach's feedback on a finished live session (docs/coach.md).
CREATE TABLE feedback (
  session_id       INTEGER PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
  json             TEXT    NOT NULL,
  table_text       TEXT    NOT NULL,
  score            REAL    NOT NULL,
  pose_score       REAL    NOT NULL,
  timing_score     REAL    NOT NULL,
  smoothness_score REAL    NOT NULL,
  created_unix     INTEGER NOT NULL
);
