# The motion domain: skeleton, quaternions, calibration, takes, routines, the coach.
# Depends on GLM only (see ../shared STYLE: no gRPC, SQLite, GLFW or libusb here).

# Built-in routine files are compiled in, so every program has them without an install step.
set(EMOTION_ROUTINE_FILES
  ${CMAKE_CURRENT_SOURCE_DIR}/routines/sun-salutation.routine
)
set(EMOTION_ROUTINES_CPP ${CMAKE_CURRENT_BINARY_DIR}/builtin_routines.cpp)
add_custom_command(
  OUTPUT ${EMOTION_ROUTINES_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${EMOTION_ROUTINES_CPP} "-DFILES=${EMOTION_ROUTINE_FILES}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_routines.cmake
  DEPENDS ${EMOTION_ROUTINE_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_routines.cmake
  COMMENT "Embedding routine files")

add_library(emotion_common STATIC
  src/quat.cpp
  src/skeleton.cpp
  src/calibration.cpp
  src/take.cpp
  src/take_file.cpp
  src/take_csv.cpp
  src/take_bvh.cpp
  src/routine.cpp
  src/joint_angles.cpp
  src/correction.cpp
  src/filter.cpp
  src/drift.cpp
  src/gate.cpp
  src/playback.cpp
  src/feedback.cpp
  src/smoothness.cpp
  src/dtw.cpp
  src/synthetic.cpp
  src/json.cpp
  src/feedback_json.cpp
  src/token_file.cpp
  ${EMOTION_ROUTINES_CPP}
)
target_include_directories(emotion_common PUBLIC include PRIVATE src)
# The alignment's inner loop (docs/coach.md) is vectorised only without errno and FP traps.
set_source_files_properties(src/dtw.cpp PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno;-fno-trapping-math")
target_link_libraries(emotion_common PUBLIC glm::glm PRIVATE emotion_warnings)

if(EMOTION_FUZZ)
  add_subdirectory(fuzz)
endif()
