# SQLite through a small RAII layer, and the schema migrations (compiled in from migrations/).
find_package(SQLite3 REQUIRED)

set(EMOTION_MIGRATION_FILES
  ${PROJECT_SOURCE_DIR}/migrations/0001_initial.sql
)
set(EMOTION_MIGRATIONS_CPP ${CMAKE_CURRENT_BINARY_DIR}/builtin_migrations.cpp)
add_custom_command(
  OUTPUT ${EMOTION_MIGRATIONS_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${EMOTION_MIGRATIONS_CPP} "-DFILES=${EMOTION_MIGRATION_FILES}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  DEPENDS ${EMOTION_MIGRATION_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_migrations.cmake
  COMMENT "Embedding schema migrations")

add_library(emotion_storage STATIC
  database.cpp
  migrations.cpp
  ${EMOTION_MIGRATIONS_CPP}
)
target_include_directories(emotion_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(emotion_storage PUBLIC emotion_common PRIVATE SQLite::SQLite3 emotion_warnings)
