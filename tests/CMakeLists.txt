find_package(GTest REQUIRED)

# rfdi_test(NAME SOURCES... LIBS ...): one GoogleTest executable, its tests registered with CTest.
function(rfdi_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main)
  gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} TEST_PREFIX "${name}."
                       PROPERTIES ENVIRONMENT "RFDI_BIN=$<TARGET_FILE:rfdi>" DISCOVERY_TIMEOUT 60)
endfunction()
include(GoogleTest)

rfdi_test(model_test SOURCES unit/model_test.cc LIBS rfdi_config rfdi_model)
rfdi_test(core_test SOURCES unit/classifier_test.cc unit/config_test.cc unit/evaluator_test.cc
          unit/supervisor_test.cc
          LIBS rfdi_config rfdi_sim)
rfdi_test(no_alloc_test SOURCES unit/no_alloc_test.cc LIBS rfdi_config rfdi_sim)
rfdi_test(plant_test SOURCES unit/plant_test.cc LIBS rfdi_config rfdi_sim)
rfdi_test(plant_accuracy_test SOURCES unit/plant_accuracy_test.cc LIBS rfdi_config rfdi_sim)
rfdi_test(translate_test SOURCES unit/translate_test.cc LIBS rfdi_dds)
rfdi_test(mcap_test SOURCES unit/mcap_test.cc LIBS rfdi_mcap)
rfdi_test(sim_recording_test SOURCES unit/sim_recording_test.cc LIBS rfdi_recording rfdi_config)
rfdi_test(rules_test SOURCES unit/rules_test.cc LIBS rfdi_dds rfdi_config rfdi_sim)
rfdi_test(node_test SOURCES unit/node_test.cc LIBS rfdi_dds)
rfdi_test(realtime_test SOURCES unit/realtime_test.cc LIBS rfdi_realtime rfdi_config)
rfdi_test(scenario_test SOURCES scenario/scenario_test.cc LIBS rfdi_config rfdi_sim rfdi_report)
rfdi_test(sweep_test SOURCES scenario/sweep_test.cc LIBS rfdi_sweep)
rfdi_test(cli_test SOURCES cli/cli_test.cc LIBS)
add_dependencies(cli_test rfdi)
# rfdi replay against rfdi sim's reports and fresh runs; rfdi calibrate against rfdi sim's traces.
rfdi_test(replay_test SOURCES cli/replay_test.cc LIBS rfdi_mcap)
add_dependencies(replay_test rfdi)
rfdi_test(calibrate_test SOURCES cli/calibrate_test.cc LIBS)
add_dependencies(calibrate_test rfdi)
# rfdi figures on a short recording; the SVGs and index.html parsed by TinyXML-2 (Fast DDS's own).
find_package(tinyxml2 CONFIG REQUIRED)
rfdi_test(figures_test SOURCES cli/figures_test.cc LIBS tinyxml2::tinyxml2 nlohmann_json::nlohmann_json)
add_dependencies(figures_test rfdi)

# The distributed system: real processes over real Fast DDS, one test at a time.
add_executable(rfdi_rogue system/rogue.cc)
target_link_libraries(rfdi_rogue PRIVATE rfdi_dds)
add_executable(system_test system/system_test.cc)
target_link_libraries(system_test PRIVATE rfdi_shm nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(system_test rfdi rfdi_rogue)
gtest_discover_tests(system_test WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} TEST_PREFIX "system_test."
                     PROPERTIES ENVIRONMENT "RFDI_BIN=$<TARGET_FILE:rfdi>" RUN_SERIAL TRUE
                     TIMEOUT 600 DISCOVERY_TIMEOUT 60)
# Left out of a sanitized build (deploy/test.sh --sanitize), so as not to build what it does not
# run: the several-hosts tests run the services' code that system_test runs (what they add is Fast
# DDS's UDP between namespaces); the recording, browser, DDS Security and outside-tool suites have
# not been run under the sanitizers yet (their code's unit tests are); the fuzz harnesses are
# sanitized in a clang build of their own.
if(RFDI_SANITIZE)
  return()
endif()
# Several hosts: three network namespaces joined by veth (as root; skipped otherwise).
add_executable(hosts_test system/hosts_test.cc)
target_link_libraries(hosts_test PRIVATE rfdi_shm nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(hosts_test rfdi)
gtest_discover_tests(hosts_test WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} TEST_PREFIX "hosts_test."
                     PROPERTIES ENVIRONMENT "RFDI_BIN=$<TARGET_FILE:rfdi>" RUN_SERIAL TRUE
                     TIMEOUT 600 DISCOVERY_TIMEOUT 60)
# Recordings (--record) read by an independent reader: the TypeScript MCAP library and OMG IDL
# decoder of tests/mcap-reader/, installed by npm ci into mcap-reader/ of the build tree (the
# fixture mcap_reader; node_modules never in the source tree).
add_test(NAME mcap_reader.install
         COMMAND ${CMAKE_SOURCE_DIR}/tests/npm_install.sh ${CMAKE_SOURCE_DIR}/tests/mcap-reader
                 ${CMAKE_BINARY_DIR}/mcap-reader)
set_tests_properties(mcap_reader.install PROPERTIES FIXTURES_SETUP mcap_reader TIMEOUT 600)
add_executable(recording_test system/recording_test.cc)
target_link_libraries(recording_test PRIVATE rfdi_shm rfdi_mcap nlohmann_json::nlohmann_json
                      GTest::gtest_main)
add_dependencies(recording_test rfdi)
gtest_discover_tests(recording_test WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} TEST_PREFIX "recording_test."
                     PROPERTIES ENVIRONMENT "RFDI_BIN=$<TARGET_FILE:rfdi>" RUN_SERIAL TRUE
                     FIXTURES_REQUIRED mcap_reader TIMEOUT 600 DISCOVERY_TIMEOUT 60)
# rfdi console in a browser: tests/browser/ (puppeteer-core driving Debian's chromium), installed
# by npm ci into browser/ of the build tree (the fixture browser).
add_test(NAME browser.install
         COMMAND ${CMAKE_SOURCE_DIR}/tests/npm_install.sh ${CMAKE_SOURCE_DIR}/tests/browser
                 ${CMAKE_BINARY_DIR}/browser)
set_tests_properties(browser.install PROPERTIES FIXTURES_SETUP browser TIMEOUT 600)
add_executable(browser_test system/browser_test.cc)
target_link_libraries(browser_test PRIVATE rfdi_shm nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(browser_test rfdi)
gtest_discover_tests(browser_test WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} TEST_PREFIX "browser_test."
                     PROPERTIES ENVIRONMENT "RFDI_BIN=$<TARGET_FILE:rfdi>" RUN_SERIAL TRUE
                     FIXTURES_REQUIRED browser TIMEOUT 600 DISCOVERY_TIMEOUT 60)
# DDS Security (deploy/security/): secured runs, and participants without credentials or rights.
add_executable(rfdi_intruder system/intruder.cc)
target_link_libraries(rfdi_intruder PRIVATE rfdi_dds nlohmann_json::nlohmann_json)
add_executable(security_test system/security_test.cc)
target_link_libraries(security_test PRIVATE rfdi_shm nlohmann_json::nlohmann_json GTest::gtest_main
                      PkgConfig::HTTPLIB)
add_dependencies(security_test rfdi rfdi_intruder)
gtest_discover_tests(security_test WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} TEST_PREFIX "security_test."
                     PROPERTIES ENVIRONMENT "RFDI_BIN=$<TARGET_FILE:rfdi>" RUN_SERIAL TRUE
                     TIMEOUT 600 DISCOVERY_TIMEOUT 60)
# Outside readers and writers against the running system: the Cyclone DDS program of
# tests/outside/ and tshark (system/outside_test.cc), one test at a time like system_test.
add_subdirectory(outside)
add_executable(outside_test system/outside_test.cc)
target_link_libraries(outside_test PRIVATE rfdi_shm nlohmann_json::nlohmann_json GTest::gtest_main)
add_dependencies(outside_test rfdi rfdi_cyclone)
gtest_discover_tests(outside_test WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} TEST_PREFIX "outside_test."
                     PROPERTIES ENVIRONMENT "RFDI_BIN=$<TARGET_FILE:rfdi>" RUN_SERIAL TRUE
                     TIMEOUT 600 DISCOVERY_TIMEOUT 60)

# The libFuzzer harnesses (tests/fuzz/): fuzz.build has deploy/fuzz.sh build them with clang in a
# tree of their own inside this one (fuzz/); then each runs RFDI_FUZZ_TEST_RUNS inputs from its
# seeds with a fixed seed, and fails on any crash.
include(${CMAKE_SOURCE_DIR}/tests/fuzz/harnesses.cmake)
set(RFDI_FUZZ_TEST_RUNS 20000 CACHE STRING "Inputs each fuzz harness runs in the test suite")
set(RFDI_FUZZ_ENV "RFDI_FUZZ_BUILD_DIR=${CMAKE_BINARY_DIR}/fuzz")
add_test(NAME fuzz.build COMMAND ${CMAKE_SOURCE_DIR}/deploy/fuzz.sh --build-only)
set_tests_properties(fuzz.build PROPERTIES FIXTURES_SETUP fuzz_build TIMEOUT 1800
                     ENVIRONMENT "${RFDI_FUZZ_ENV}")
foreach(h ${RFDI_FUZZ_HARNESSES})
  add_test(NAME fuzz.${h} COMMAND ${CMAKE_SOURCE_DIR}/deploy/fuzz.sh --no-build ${RFDI_FUZZ_TEST_RUNS} ${h})
  set_tests_properties(fuzz.${h} PROPERTIES FIXTURES_REQUIRED fuzz_build TIMEOUT 600
                       ENVIRONMENT "${RFDI_FUZZ_ENV}")
endforeach()
