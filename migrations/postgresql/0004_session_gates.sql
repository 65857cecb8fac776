-- Schema version 4: what the milestone gate did in a finished live session, one row a milestone
-- (TakeInfo::gate; docs/coach.md §4): how long the expert waited there, the hold the gate
-- required, the tolerance in effect when it completed (the policy's widening included), and
-- whether the policy let the player go on without the pose. Stored with the feedback, in the same
-- transaction; the session's exported take carries them (take file version 3), so that whoever
-- rates that take gets the feedback the server stored. Sessions finished before this version have
-- none; their exports take the skipped milestones from the feedback, as before. The same table as
-- migrations/sqlite/0004_session_gates.sql, in PostgreSQL's types.
CREATE TABLE session_gates (
  session_id      BIGINT           NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  milestone       BIGINT           NOT NULL CHECK (milestone BETWEEN 1 AND 1000),
  waited_s        DOUBLE PRECISION NOT NULL CHECK (waited_s >= 0 AND waited_s <= 3600),
  required_hold_s DOUBLE PRECISION NOT NULL CHECK (required_hold_s >= 0 AND required_hold_s <= 3600),
  tolerance_deg   DOUBLE PRECISION NOT NULL CHECK (tolerance_deg > 0 AND tolerance_deg <= 180),
  skipped         BIGINT           NOT NULL CHECK (skipped IN (0, 1)),
  PRIMARY KEY (session_id, milestone)
);
