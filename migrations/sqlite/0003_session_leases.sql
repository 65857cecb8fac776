-- Schema version 3: session leases. A live session runs on one server replica at a time (the
-- gate, the expert clock, its watchers): the replica that holds its lease, renewed every second
-- and good for a few seconds more (docs/server.md, "Replicas"). owner names the replica: its
-- advertised address, '#', and an id of the running process; NULL when no one holds the session.
-- lease_expires_ms: Unix milliseconds by the owner's clock. Servers started without
-- --advertise take no leases.
ALTER TABLE sessions ADD COLUMN owner TEXT;
ALTER TABLE sessions ADD COLUMN lease_expires_ms BIGINT NOT NULL DEFAULT 0;

-- A replica renews the leases it holds with one statement a second.
CREATE INDEX sessions_by_owner ON sessions(owner) WHERE owner IS NOT NULL;
