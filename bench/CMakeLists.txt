add_executable(rfdi_bench bench.cc)
target_link_libraries(rfdi_bench PRIVATE rfdi_config rfdi_sim benchmark::benchmark)
target_compile_definitions(rfdi_bench PRIVATE RFDI_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
