# The libFuzzer harnesses (README "Fuzzing"): built only with -DRFDI_FUZZ=ON and clang++, which
# compiles everything with coverage, AddressSanitizer and UndefinedBehaviorSanitizer; this build
# holds only the libraries the harnesses need (no services, no tests). deploy/fuzz.sh runs them.
include(${CMAKE_CURRENT_SOURCE_DIR}/harnesses.cmake)

# The translators alone: the rest of rfdi_dds needs a participant.
add_library(rfdi_fuzz_translate ${CMAKE_SOURCE_DIR}/common/dds/translate.cc)
target_link_libraries(rfdi_fuzz_translate PUBLIC rfdi_msgs rfdi_supervise rfdi_control)

foreach(h config_text config_set config_fault config_mismatch)
  add_executable(fuzz_${h} ${h}.cc)
  target_link_libraries(fuzz_${h} PRIVATE rfdi_config)
endforeach()
add_executable(fuzz_wire wire.cc)
target_link_libraries(fuzz_wire PRIVATE rfdi_fuzz_translate nlohmann_json::nlohmann_json)
# The MCAP reader alone (rfdi_mcap: no DDS).
add_executable(fuzz_mcap mcap.cc)
target_link_libraries(fuzz_mcap PRIVATE rfdi_mcap)

foreach(h ${RFDI_FUZZ_HARNESSES})
  target_compile_options(fuzz_${h} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${h} PRIVATE -fsanitize=fuzzer)
endforeach()

# Writes the wire harness's seeds (tests/fuzz/corpus/wire/): make_wire_corpus DIR.
add_executable(make_wire_corpus make_wire_corpus.cc)
target_link_libraries(make_wire_corpus PRIVATE rfdi_fuzz_translate)
# Writes the mcap harness's seeds (tests/fuzz/corpus/mcap/) from a real recording:
# make_mcap_corpus RECORDING.mcap DIR (its first lines say how).
add_executable(make_mcap_corpus make_mcap_corpus.cc)
target_link_libraries(make_mcap_corpus PRIVATE rfdi_mcap)
