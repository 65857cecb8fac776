# A benchmark measures optimised code: the build type's flags, without the tests' -O0.
get_property(bench_options DIRECTORY PROPERTY COMPILE_OPTIONS)
list(REMOVE_ITEM bench_options -O0)
set_property(DIRECTORY PROPERTY COMPILE_OPTIONS ${bench_options})

find_package(benchmark REQUIRED)

add_executable(feedback_bench feedback_bench.cpp)
target_link_libraries(feedback_bench PRIVATE emotion_common benchmark::benchmark emotion_warnings)

# The BVH import of the CMU recording and the MT Manager import of OpenSense's MTw (tests/data),
# each against reading the same take's CSV.
add_executable(import_bench import_bench.cpp)
target_link_libraries(import_bench PRIVATE emotion_common emotion_test_support benchmark::benchmark emotion_warnings)

# The orientation filter for raw sensors against integrating the increments alone.
add_executable(filter_bench filter_bench.cpp)
target_link_libraries(filter_bench PRIVATE emotion_common emotion_test_support benchmark::benchmark emotion_warnings)

if(TARGET emotion_agent_lib)
  add_executable(agent_latency_bench agent_latency_bench.cpp ../capture-agent/fake_xbus_device.cpp)
  target_include_directories(agent_latency_bench PRIVATE ../capture-agent)
  target_link_libraries(agent_latency_bench PRIVATE emotion_agent_lib emotion_client emotion_proto emotion_test_support
                        emotion_warnings util)
endif()

# The session server under N concurrent sessions (a program, not a test: docs/benchmarks.md).
if(TARGET emotion_server_lib)
  # The bare gRPC relay it compares the server with (--relay).
  add_executable(bare_relay bare_relay.cpp)
  target_link_libraries(bare_relay PRIVATE emotion_proto emotion_warnings)
  add_executable(load_generator load_generator.cpp)
  target_link_libraries(load_generator PRIVATE emotion_server_lib emotion_client emotion_test_support
                        emotion_test_server emotion_test_database emotion_warnings)
  target_compile_definitions(load_generator PRIVATE BARE_RELAY_PATH="$<TARGET_FILE:bare_relay>")
  add_dependencies(load_generator bare_relay)
  # SQLite statements kept compiled against compiled for each use.
  find_package(SQLite3 REQUIRED)
  add_executable(storage_bench storage_bench.cpp)
  target_link_libraries(storage_bench PRIVATE emotion_storage SQLite::SQLite3 benchmark::benchmark emotion_warnings)
  # Resident memory per live session against its length (docs/benchmarks.md).
  add_executable(session_memory session_memory.cpp)
  target_link_libraries(session_memory PRIVATE emotion_server_lib emotion_test_support emotion_warnings)
  # The portal under many therapists at once (a program: docs/benchmarks.md, "Portal").
  if(TARGET emotion_web_lib)
    add_executable(portal_load portal_load.cpp)
    target_include_directories(portal_load PRIVATE ../web)
    target_link_libraries(portal_load PRIVATE emotion_web_lib emotion_server_fixture emotion_warnings)
    # A large clinic's patients' list: one call per patient against ListPatientOverviews.
    add_executable(patient_list patient_list.cpp)
    target_include_directories(patient_list PRIVATE ../web)
    target_link_libraries(patient_list PRIVATE emotion_web_lib emotion_server_fixture emotion_warnings)
    # The portal's page templates against writing the page by hand (docs/benchmarks.md).
    add_executable(templates_bench templates_bench.cpp)
    target_include_directories(templates_bench PRIVATE ../web)
    target_link_libraries(templates_bench PRIVATE emotion_web_lib benchmark::benchmark emotion_warnings)
  endif()
endif()
