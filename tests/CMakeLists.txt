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

rfdi_test(model_test SOURCES unit/model_test.cc LIBS rfdi_model)
rfdi_test(core_test SOURCES unit/classifier_test.cc unit/config_test.cc
          LIBS rfdi_config rfdi_sim)
rfdi_test(no_alloc_test SOURCES unit/no_alloc_test.cc LIBS rfdi_config rfdi_sim)
rfdi_test(scenario_test SOURCES scenario/scenario_test.cc LIBS rfdi_config rfdi_sim rfdi_report)
rfdi_test(cli_test SOURCES cli/cli_test.cc LIBS)
add_dependencies(cli_test rfdi)
