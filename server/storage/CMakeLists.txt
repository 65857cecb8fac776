# The storage layer: SQLite and PostgreSQL (libpq) behind one small RAII interface, a pool of
# connections, and the schema migrations of both engines (compiled in from migrations/).
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)

set(EMOTION_SQLITE_MIGRATIONS
  ${PROJECT_SOURCE_DIR}/migrations/sqlite/0001_initial.sql
  ${PROJECT_SOURCE_DIR}/migrations/sqlite/0002_one_open_session.sql
  ${PROJECT_SOURCE_DIR}/migrations/sqlite/0003_session_leases.sql
  ${PROJECT_SOURCE_DIR}/migrations/sqlite/0004_session_gates.sql
  ${PROJECT_SOURCE_DIR}/migrations/sqlite/0005_worn_segments.sql
  ${PROJECT_SOURCE_DIR}/migrations/sqlite/0006_expert_recordings.sql
  ${PROJECT_SOURCE_DIR}/migrations/sqlite/0007_home_programme.sql
)
set(EMOTION_POSTGRES_MIGRATIONS
  ${PROJECT_SOURCE_DIR}/migrations/postgresql/0001_initial.sql
  ${PROJECT_SOURCE_DIR}/migrations/postgresql/0002_one_open_session.sql
  ${PROJECT_SOURCE_DIR}/migrations/postgresql/0003_session_leases.sql
  ${PROJECT_SOURCE_DIR}/migrations/postgresql/0004_session_gates.sql
  ${PROJECT_SOURCE_DIR}/migrations/postgresql/0005_worn_segments.sql
  ${PROJECT_SOURCE_DIR}/migrations/postgresql/0006_expert_recordings.sql
  ${PROJECT_SOURCE_DIR}/migrations/postgresql/0007_home_programme.sql
)
set(EMOTION_MIGRATIONS_CPP ${CMAKE_CURRENT_BINARY_DIR}/builtin_migrations.cpp)
# The lists travel to the script joined with '|': a ';' would split the command's arguments.
string(REPLACE ";" "|" sqlite_files "${EMOTION_SQLITE_MIGRATIONS}")
string(REPLACE ";" "|" postgres_files "${EMOTION_POSTGRES_MIGRATIONS}")
add_custom_command(
  OUTPUT ${EMOTION_MIGRATIONS_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${EMOTION_MIGRATIONS_CPP} "-DSQLITE=${sqlite_files}"
          "-DPOSTGRES=${postgres_files}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  DEPENDS ${EMOTION_SQLITE_MIGRATIONS} ${EMOTION_POSTGRES_MIGRATIONS}
          ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  COMMENT "Embedding schema migrations"
  VERBATIM)

add_library(emotion_storage STATIC
  database.cpp
  sqlite.cpp
  postgres.cpp
  pool.cpp
  migrations.cpp
  ${EMOTION_MIGRATIONS_CPP}
)
target_include_directories(emotion_storage PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(emotion_storage PUBLIC emotion_common
                      PRIVATE SQLite::SQLite3 PostgreSQL::PostgreSQL emotion_ops emotion_warnings)
