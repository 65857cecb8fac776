# libFuzzer targets for the sensor parsers (docs/capture-agent.md, "Fuzzing"). Only with
# -DEMOTION_FUZZ=ON and clang: cmake -DCMAKE_CXX_COMPILER=clang++ -DEMOTION_FUZZ=ON ...
set(EMOTION_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
foreach(target xbus_fuzz mtb_fuzz slimevr_fuzz)
  add_executable(${target} ${target}.cpp ../sources/xsens/xbus.cpp ../sources/xsens/mtb.cpp
                           ../sources/slimevr/slimevr.cpp)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${target} PRIVATE ${EMOTION_FUZZ_FLAGS})
  target_link_options(${target} PRIVATE ${EMOTION_FUZZ_FLAGS})
  target_link_libraries(${target} PRIVATE emotion_common emotion_warnings)
endforeach()
