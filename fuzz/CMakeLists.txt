# libFuzzer targets, one per parser of files users bring (FACEWORK_FUZZ=ON, clang only).
# Not part of the default build or test run: fuzz/run.sh (./dev.sh fuzz)
# configures build-fuzz/ with clang and runs each target for a bounded time.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "FACEWORK_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

# The libraries under test get coverage instrumentation and AddressSanitizer;
# the fuzz programs link libFuzzer's main.
set(FACEWORK_FUZZ_FLAGS -g -O1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined)
foreach(lib facework_core facework_segmentation facework_capture facework_hmm)
  target_compile_options(${lib} PRIVATE ${FACEWORK_FUZZ_FLAGS} -fsanitize=fuzzer-no-link)
  target_link_options(${lib} INTERFACE -fsanitize=address,undefined)
endforeach()

function(facework_add_fuzzer name library)
  add_executable(fuzz_${name} fuzz_${name}.cc)
  target_compile_options(fuzz_${name} PRIVATE ${FACEWORK_FUZZ_FLAGS} -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${name} PRIVATE ${library} $<BUILD_INTERFACE:facework_warnings>)
endfunction()
foreach(name textgrid htk_label mlf eaf tiers_csv tiers_json)
  facework_add_fuzzer(${name} facework::segmentation)
endforeach()
facework_add_fuzzer(trajectory facework::core)
foreach(name c3d trc detections hand_labels)
  facework_add_fuzzer(${name} facework::capture)
endforeach()
foreach(name htk_mmf htk_parameters hmm_binary trees)
  facework_add_fuzzer(${name} facework::hmm)
endforeach()
