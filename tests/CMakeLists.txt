# The tests' own code is compiled without optimisation, whatever the build type: it builds a third
# faster, and a test spends its time in the code under test, which keeps the build type's flags.
# The benchmarks take those flags back (bench/CMakeLists.txt).
add_compile_options(-O0)

include(Catch)

# Catch2's main, compiled once for every test program.
add_library(emotion_catch_main STATIC catch_main.cpp)
target_link_libraries(emotion_catch_main PUBLIC Catch2::Catch2)

# Real recordings (tests/data/*/README.md), kept compressed in the repository and decompressed
# into the build tree at build time; support/real_motion.h gives their paths.
set(EMOTION_CMU_144_30_GZ ${CMAKE_CURRENT_SOURCE_DIR}/data/cmu-144_30/144_30.bvh.gz)
set(EMOTION_CMU_144_30_BVH ${CMAKE_CURRENT_BINARY_DIR}/data/cmu-144_30/144_30.bvh)
add_custom_command(
  OUTPUT ${EMOTION_CMU_144_30_BVH}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/data/cmu-144_30
  COMMAND sh -c "gzip -dc \"$0\" > \"$1.tmp\" && mv \"$1.tmp\" \"$1\"" ${EMOTION_CMU_144_30_GZ}
          ${EMOTION_CMU_144_30_BVH}
  DEPENDS ${EMOTION_CMU_144_30_GZ}
  COMMENT "Decompressing tests/data/cmu-144_30/144_30.bvh.gz"
  VERBATIM)
# OpenSim's OpenSense example: eight Xsens MTw exported as text by MT Manager, and its sensor map.
set(EMOTION_OPENSENSE_XZ ${CMAKE_CURRENT_SOURCE_DIR}/data/opensense-mtw/opensense-mtw.tar.xz)
set(EMOTION_OPENSENSE_DIR ${CMAKE_CURRENT_BINARY_DIR}/data/opensense-mtw)
add_custom_command(
  OUTPUT ${EMOTION_OPENSENSE_DIR}/myIMUMappings.xml
  COMMAND ${CMAKE_COMMAND} -E tar xf ${EMOTION_OPENSENSE_XZ}
  DEPENDS ${EMOTION_OPENSENSE_XZ}
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/data
  COMMENT "Unpacking tests/data/opensense-mtw/opensense-mtw.tar.xz"
  VERBATIM)
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/data)
add_custom_target(emotion_real_motion_data
  DEPENDS ${EMOTION_CMU_144_30_BVH} ${EMOTION_OPENSENSE_DIR}/myIMUMappings.xml)

# Helpers shared by tests: temporary folders, paths of built programs, the real recordings.
add_library(emotion_test_support STATIC support/png_reader.cpp)
target_include_directories(emotion_test_support PUBLIC support)
find_package(ZLIB REQUIRED)
target_link_libraries(emotion_test_support PRIVATE ZLIB::ZLIB emotion_warnings)
# Public: support/real_motion.h is read by the tests of several folders.
target_compile_definitions(emotion_test_support
  PUBLIC EMOTION_CMU_144_30_BVH="${EMOTION_CMU_144_30_BVH}" EMOTION_OPENSENSE_DIR="${EMOTION_OPENSENSE_DIR}")
add_dependencies(emotion_test_support emotion_real_motion_data)

# The emotion-server program as a child process (support/server_process.h), for the server's and
# the agent's tests and the load generator.
if(EMOTION_BUILD_SERVER)
  add_library(emotion_test_server STATIC support/server_process.cpp)
  target_include_directories(emotion_test_server PUBLIC support)
  target_link_libraries(emotion_test_server PUBLIC emotion_proto PRIVATE emotion_warnings)
  target_compile_definitions(emotion_test_server PRIVATE
    EMOTION_SERVER_PATH="$<TARGET_FILE:emotion-server>")
  add_dependencies(emotion_test_server emotion-server)
  # The database of a server test: an SQLite file, or a database of its own in the run's
  # PostgreSQL cluster (support/test_database.h, support/postgres.sh).
  add_library(emotion_test_database STATIC support/test_database.cpp)
  target_include_directories(emotion_test_database PUBLIC support)
  target_link_libraries(emotion_test_database PUBLIC emotion_storage PRIVATE emotion_warnings)
endif()

add_subdirectory(common)
add_subdirectory(emotionctl)
add_subdirectory(ops)
if(EMOTION_BUILD_SERVER)
  add_subdirectory(server)
endif()
if(EMOTION_BUILD_AGENT)
  add_subdirectory(capture-agent)
endif()
if(EMOTION_BUILD_CLIENT)
  add_subdirectory(client)
endif()
if(EMOTION_BUILD_SERVER AND EMOTION_BUILD_AGENT AND EMOTION_BUILD_CLIENT)
  add_subdirectory(e2e)
endif()
if(EMOTION_BUILD_SERVER)
  add_subdirectory(deploy)
endif()
if(EMOTION_BUILD_SERVER AND EMOTION_BUILD_AGENT AND EMOTION_BUILD_WEB)
  add_subdirectory(web)
endif()
if(EMOTION_BUILD_BENCH)
  add_subdirectory(bench)
endif()
