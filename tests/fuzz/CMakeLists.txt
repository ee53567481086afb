# libFuzzer target for the wire decoder (tests/fuzz/README.md). Off by default and clang only,
# so the normal gcc build never sees -fsanitize=fuzzer.
option(DCA_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

if(NOT DCA_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "DCA_FUZZ needs clang (configure with -DCMAKE_CXX_COMPILER=clang++); "
                  "no fuzzer is built")
  return()
endif()

# Only the decoder and what it uses: all of dca_common would drag ZeroMQ and spdlog into the
# build without adding any code the fuzzer reaches.
add_executable(wire_fuzzer
  wire_fuzzer.cpp
  ${PROJECT_SOURCE_DIR}/common/wire/messages.cpp
  ${PROJECT_SOURCE_DIR}/common/design_point.cpp
)
target_include_directories(wire_fuzzer PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(wire_fuzzer PRIVATE nlohmann_json::nlohmann_json)
# AddressSanitizer and UBSan turn silent memory and arithmetic errors into crashes the fuzzer
# can find; -fno-sanitize-recover makes UB fatal instead of a log line.
set(DCA_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_compile_options(wire_fuzzer PRIVATE ${DCA_FUZZ_FLAGS} -fno-omit-frame-pointer)
target_link_options(wire_fuzzer PRIVATE ${DCA_FUZZ_FLAGS})

# A quick regression check for ctest: every seed must decode or be rejected cleanly, and
# round-trip. Real fuzzing is a separate, long run (tests/fuzz/README.md).
add_test(NAME wire_fuzzer_seed_corpus
  COMMAND wire_fuzzer -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set_tests_properties(wire_fuzzer_seed_corpus PROPERTIES LABELS fuzz TIMEOUT 120)
