cmake_minimum_required(VERSION 3.22)
project(rfdi VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2")
add_compile_options(-Wall -Wextra)

# RFDI_SANITIZE: everything built with AddressSanitizer and UndefinedBehaviorSanitizer; any report
# ends the process (no recovery), so a test that triggers one fails (./deploy/test.sh --sanitize).
option(RFDI_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(RFDI_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# RFDI_FUZZ: only the libFuzzer harnesses of tests/fuzz/ and the libraries they need, everything
# instrumented for coverage, AddressSanitizer and UndefinedBehaviorSanitizer. Needs clang++
# (-DCMAKE_CXX_COMPILER=clang++); deploy/fuzz.sh configures, builds and runs it.
option(RFDI_FUZZ "Build only the libFuzzer harnesses (clang++)" OFF)
if(RFDI_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -gline-tables-only)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Protobuf REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

include_directories(${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})

# --- configuration schema and the compiled-in defaults -----------------------------------------
set(DEFAULTS_CC ${CMAKE_BINARY_DIR}/common/config/defaults_text.cc)
add_custom_command(
  OUTPUT ${DEFAULTS_CC}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_SOURCE_DIR}/deploy/config/defaults.pbtxt -DOUT=${DEFAULTS_CC}
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${CMAKE_SOURCE_DIR}/deploy/config/defaults.pbtxt ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake)

# --- the numerical core: one library per area, no DDS, no logging ------------------------------
add_library(rfdi_model common/model/robot_model.cc)
target_link_libraries(rfdi_model PUBLIC Eigen3::Eigen)

add_library(rfdi_plant common/plant/plant.cc common/plant/fault.cc)
target_link_libraries(rfdi_plant PUBLIC rfdi_model)

add_library(rfdi_control common/control/controller.cc common/rules/command_schedule.cc)
target_link_libraries(rfdi_control PUBLIC rfdi_model)

add_library(rfdi_fdi common/fdi/detector.cc common/fdi/identifier.cc)
target_link_libraries(rfdi_fdi PUBLIC rfdi_model)

add_library(rfdi_supervise common/supervise/classifier.cc common/supervise/supervisor.cc)
target_link_libraries(rfdi_supervise PUBLIC rfdi_fdi rfdi_control)

add_library(rfdi_config common/config/rfdi_config.proto common/config/config.cc
            common/config/config_build.cc ${DEFAULTS_CC})
# Generated as build/common/config/rfdi_config.pb.{h,cc}: included as "common/config/...".
protobuf_generate(TARGET rfdi_config LANGUAGE cpp IMPORT_DIRS ${CMAKE_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_BINARY_DIR})
target_include_directories(rfdi_config PUBLIC ${CMAKE_BINARY_DIR})
target_link_libraries(rfdi_config PUBLIC protobuf::libprotobuf rfdi_plant rfdi_supervise)

add_library(rfdi_sim common/sim/simulation.cc common/sim/evaluator.cc common/sim/estimators.cc
            common/sim/replay.cc common/sim/calibrate.cc)
target_link_libraries(rfdi_sim PUBLIC rfdi_plant rfdi_control rfdi_fdi rfdi_supervise)

add_library(rfdi_report common/report/report.cc common/report/trace.cc)
target_link_libraries(rfdi_report PUBLIC rfdi_sim nlohmann_json::nlohmann_json)

add_library(rfdi_sweep common/sim/sweep.cc)
target_link_libraries(rfdi_sweep PUBLIC rfdi_config rfdi_sim rfdi_report)

# --- DDS types, generated at build time by fastddsgen (with type objects for DDS tools) --------
find_package(fastrtps 2.9 REQUIRED)
find_package(spdlog REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)
set(IDL_OUT ${CMAKE_BINARY_DIR}/idl)
set(IDL_SOURCES ${IDL_OUT}/rfdi.cxx ${IDL_OUT}/rfdiPubSubTypes.cxx ${IDL_OUT}/rfdiTypeObject.cxx)
add_custom_command(
  OUTPUT ${IDL_SOURCES} ${IDL_OUT}/rfdi.h ${IDL_OUT}/rfdiPubSubTypes.h ${IDL_OUT}/rfdiTypeObject.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${IDL_OUT}
  COMMAND ${FASTDDSGEN} -typeobject -replace -d ${IDL_OUT} ${CMAKE_SOURCE_DIR}/idl/rfdi.idl
  DEPENDS ${CMAKE_SOURCE_DIR}/idl/rfdi.idl
  COMMENT "fastddsgen idl/rfdi.idl")
add_library(rfdi_msgs ${IDL_SOURCES})
# Generated code: included as "idl/rfdi.h"; its own includes are by bare name.
target_include_directories(rfdi_msgs PUBLIC ${CMAKE_BINARY_DIR} ${IDL_OUT})
target_compile_options(rfdi_msgs PRIVATE -w)
target_link_libraries(rfdi_msgs PUBLIC fastrtps)

# The MCAP format alone (common/record/, no DDS): defined before the fuzz build stops (it fuzzes
# the reader).
add_library(rfdi_mcap common/record/mcap.cc common/record/mcap_writer.cc common/record/mcap_reader.cc)

if(RFDI_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()
if(RFDI_SANITIZE)
  # Fast DDS's own new-delete-type-mismatch, in its writer's and reader's destructors only, is let
  # through in every program that uses it (deploy/sanitize/fastdds_delete.cc says why and how).
  add_library(rfdi_fastdds_delete OBJECT deploy/sanitize/fastdds_delete.cc)
  target_link_libraries(rfdi_msgs INTERFACE $<TARGET_OBJECTS:rfdi_fastdds_delete>)
endif()

# --- DDS helpers (participant, translators, heartbeats) and the services' shared shell ----------
# The default Fast DDS profile, compiled in: the same whether rfdi runs from this tree or installed.
set(PROFILE_CC ${CMAKE_BINARY_DIR}/common/dds/default_profile.cc)
add_custom_command(
  OUTPUT ${PROFILE_CC}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_SOURCE_DIR}/deploy/dds/local.xml -DOUT=${PROFILE_CC}
          -DNAME=kDefaultProfileXml -P ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${CMAKE_SOURCE_DIR}/deploy/dds/local.xml ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake)
# And the one a participant under DDS Security uses by default (discovery over loopback unicast).
set(SECURE_PROFILE_CC ${CMAKE_BINARY_DIR}/common/dds/secure_profile.cc)
add_custom_command(
  OUTPUT ${SECURE_PROFILE_CC}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_SOURCE_DIR}/deploy/dds/secure.xml -DOUT=${SECURE_PROFILE_CC}
          -DNAME=kSecureProfileXml -P ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${CMAKE_SOURCE_DIR}/deploy/dds/secure.xml ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake)
add_library(rfdi_dds ${PROFILE_CC} ${SECURE_PROFILE_CC} common/dds/node.cc common/dds/translate.cc common/dds/health.cc common/dds/outbox.cc
            common/dds/peer_watch.cc common/dds/security.cc)
target_link_libraries(rfdi_dds PUBLIC rfdi_msgs rfdi_supervise rfdi_control)

# --- recordings (common/record/): rfdi's channels on the MCAP format (rfdi_mcap, above) ----------
# Every recording carries the IDL as its schemas, and the version and commit that wrote it.
set(IDL_TEXT_CC ${CMAKE_BINARY_DIR}/common/record/idl_text.cc)
add_custom_command(
  OUTPUT ${IDL_TEXT_CC}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_SOURCE_DIR}/idl/rfdi.idl -DOUT=${IDL_TEXT_CC}
          -DNAME=kRfdiIdl -P ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${CMAKE_SOURCE_DIR}/idl/rfdi.idl ${CMAKE_SOURCE_DIR}/cmake/embed_text.cmake)
set(VERSION_CC ${CMAKE_BINARY_DIR}/common/record/version_info.cc)
add_custom_target(rfdi_version_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${VERSION_CC} -DVERSION=${PROJECT_VERSION}
          -P ${CMAKE_SOURCE_DIR}/cmake/version_info.cmake
  BYPRODUCTS ${VERSION_CC})
add_library(rfdi_recording common/record/recording.cc common/record/sim_recording.cc
            common/record/replay_reader.cc
            ${IDL_TEXT_CC} ${VERSION_CC})
add_dependencies(rfdi_recording rfdi_version_info)
target_link_libraries(rfdi_recording PUBLIC rfdi_mcap rfdi_dds rfdi_sim rfdi_config)

# The realtime scheduling of the loop's processes (SCHED_FIFO, mlockall, affinity).
add_library(rfdi_realtime common/util/realtime.cc)
target_link_libraries(rfdi_realtime PUBLIC rfdi_config)

add_library(rfdi_service services/common/service.cc services/common/log.cc)
target_link_libraries(rfdi_service PUBLIC rfdi_config rfdi_dds rfdi_realtime spdlog::spdlog CLI11::CLI11
                      nlohmann_json::nlohmann_json)
target_compile_definitions(rfdi_service PRIVATE RFDI_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# rfdi_service_exe(NAME SOURCES... LIBS ...): one executable per service, named rfdi-NAME.
function(rfdi_service_exe name)
  cmake_parse_arguments(S "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(rfdi-${name} ${S_SOURCES})
  target_link_libraries(rfdi-${name} PRIVATE rfdi_service ${S_LIBS})
endfunction()
rfdi_service_exe(plant SOURCES services/plant/main.cc LIBS rfdi_sim)
rfdi_service_exe(controller SOURCES services/controller/main.cc LIBS rfdi_sim)
rfdi_service_exe(detector SOURCES services/detector/main.cc LIBS rfdi_sim)
rfdi_service_exe(identifier SOURCES services/identifier/main.cc LIBS rfdi_sim)
rfdi_service_exe(supervisor SOURCES services/supervisor/main.cc LIBS rfdi_sim)
rfdi_service_exe(recorder SOURCES services/recorder/main.cc LIBS rfdi_sim rfdi_report rfdi_recording)

# --- executables --------------------------------------------------------------------------------
add_library(rfdi_shm services/rfdi/shm.cc)
add_executable(rfdi services/rfdi/main.cc services/rfdi/summary.cc services/rfdi/run.cc
               services/rfdi/console.cc services/rfdi/inspect.cc services/rfdi/sweep.cc
               services/rfdi/recording.cc services/rfdi/figures.cc services/rfdi/replay.cc
               services/rfdi/calibrate.cc services/rfdi/webconsole.cc)
# rfdi console's HTTP server: Debian's cpp-httplib, a compiled library (its pkg-config file
# carries the definitions it was built with, which its header's classes depend on).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_link_libraries(rfdi PRIVATE rfdi_service rfdi_shm rfdi_sim rfdi_report rfdi_sweep
                      rfdi_recording PkgConfig::HTTPLIB)
set_source_files_properties(services/rfdi/sweep.cc PROPERTIES
                            COMPILE_DEFINITIONS RFDI_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# rfdi run starts the services: build them with it.
add_dependencies(rfdi rfdi-plant rfdi-controller rfdi-detector rfdi-identifier rfdi-supervisor
                 rfdi-recorder)

# --- tests and benchmarks ------------------------------------------------------------------------
include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
find_package(benchmark QUIET)
# Timings of a sanitized build measure the sanitizers: no benchmarks then.
if(benchmark_FOUND AND NOT RFDI_SANITIZE)
  add_subdirectory(bench)
endif()
