#!/bin/sh
# Run once by the postgres image, on an empty data volume (compose.yaml mounts it into
# /docker-entrypoint-initdb.d): the server's role, with the password from EMOTION_DB_PASSWORD
# and no superuser rights, and its database. The schema is the server's: the first replica that
# starts makes it. On machines, do the same by hand (deploy/group/README.md).
psql -v ON_ERROR_STOP=1 -v pw="$EMOTION_DB_PASSWORD" --username "$POSTGRES_USER" --dbname postgres <<'SQL'
CREATE ROLE emotion LOGIN PASSWORD :'pw';
CREATE DATABASE emotion OWNER emotion;
SQL
