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

add_library(rfdi_control common/control/controller.cc)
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

add_library(rfdi_sim common/sim/simulation.cc common/sim/evaluator.cc)
target_link_libraries(rfdi_sim PUBLIC rfdi_plant rfdi_control rfdi_fdi rfdi_supervise)

add_library(rfdi_report common/report/report.cc)
target_link_libraries(rfdi_report PUBLIC rfdi_sim nlohmann_json::nlohmann_json)

# --- executables --------------------------------------------------------------------------------
add_executable(rfdi services/rfdi/main.cc services/rfdi/trace.cc services/rfdi/summary.cc)
target_link_libraries(rfdi PRIVATE rfdi_config rfdi_sim rfdi_report CLI11::CLI11)

# --- tests and benchmarks ------------------------------------------------------------------------
include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_subdirectory(bench)
endif()
