-- Schema version 2: at most one open (active or interrupted) session per patient, whichever
-- server starts it (several servers on one database: docs/storage.md). The database keeps the
-- rule, so two starts at once cannot both leave theirs open. state: 1 active, 2 interrupted,
-- 4 ended (emotion.v1.SessionState).

-- A database from before may hold more than one for a patient (a start that raced another):
-- the newest stays open, the others end.
UPDATE sessions SET state = 4, ended_unix = CAST(strftime('%s', 'now') AS INTEGER)
  WHERE state IN (1, 2)
    AND id NOT IN (SELECT max(id) FROM sessions WHERE state IN (1, 2) GROUP BY patient_id);

CREATE UNIQUE INDEX sessions_one_open ON sessions(patient_id) WHERE state IN (1, 2);
