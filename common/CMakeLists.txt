# The motion domain: skeleton, quaternions, calibration, takes, routines, the coach.
# Depends on GLM only (see ../shared STYLE: no gRPC, SQLite, GLFW or libusb here).

# Built-in routine files are compiled in, so every program has them without an install step; a
# routine recorded from a person also ships its expert take beside its file.
set(EMOTION_ROUTINE_FILES
  ${CMAKE_CURRENT_SOURCE_DIR}/routines/sun-salutation.routine
  ${CMAKE_CURRENT_SOURCE_DIR}/routines/sun-salutation-a.routine
)
set(EMOTION_ROUTINE_TAKES
  ${CMAKE_CURRENT_SOURCE_DIR}/routines/sun-salutation-a.take
)
set(EMOTION_ROUTINES_CPP ${CMAKE_CURRENT_BINARY_DIR}/builtin_routines.cpp)
emotion_embed_files(kBuiltinRoutineFiles emotion ${EMOTION_ROUTINES_CPP} "the built-in routines"
                    ${EMOTION_ROUTINE_FILES})
# The takes are binary: embed_takes.cmake writes them as byte arrays.
set(EMOTION_TAKES_CPP ${CMAKE_CURRENT_BINARY_DIR}/builtin_takes.cpp)
add_custom_command(
  OUTPUT ${EMOTION_TAKES_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${EMOTION_TAKES_CPP} "-DFILES=${EMOTION_ROUTINE_TAKES}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_takes.cmake
  DEPENDS ${EMOTION_ROUTINE_TAKES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_takes.cmake
  COMMENT "Embedding the built-in routines' expert takes"
  VERBATIM)

add_library(emotion_common STATIC
  src/quat.cpp
  src/skeleton.cpp
  src/calibration.cpp
  src/take.cpp
  src/take_file.cpp
  src/file_read.cpp
  src/take_csv.cpp
  src/take_bvh.cpp
  src/take_opensense.cpp
  src/bvh_reader.cpp
  src/bvh_skeleton_map.cpp
  src/bvh_import.cpp
  src/mtmanager_import.cpp
  src/routine.cpp
  src/routine_text.cpp
  src/authoring.cpp
  src/orientation_filter.cpp
  src/joint_angles.cpp
  src/correction.cpp
  src/filter.cpp
  src/drift.cpp
  src/gate.cpp
  src/playback.cpp
  src/feedback.cpp
  src/feedback_options.cpp
  src/smoothness.cpp
  src/dtw.cpp
  src/vector_math.cpp
  src/synthetic.cpp
  src/json.cpp
  src/feedback_json.cpp
  src/programme.cpp
  ${EMOTION_ROUTINES_CPP}
  ${EMOTION_TAKES_CPP}
)
target_include_directories(emotion_common PUBLIC include PRIVATE src)
# The coach's inner loops (docs/coach.md, "Speed") are vectorised only without errno and FP
# traps: the alignment's local costs and SPARC's transforms.
set_source_files_properties(src/dtw.cpp src/smoothness.cpp
                            PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno;-fno-trapping-math")
# Only the array loops of vector_math.cpp: fast-math is what makes GCC use glibc's vector atan2.
set_source_files_properties(src/vector_math.cpp PROPERTIES COMPILE_OPTIONS "-O3;-ffast-math")
target_link_libraries(emotion_common PUBLIC glm::glm PRIVATE emotion_warnings)

if(EMOTION_FUZZ)
  add_subdirectory(fuzz)
endif()
