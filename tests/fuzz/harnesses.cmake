# The libFuzzer harnesses of tests/fuzz/ (one executable fuzz_NAME each, seeds in corpus/NAME/):
# read by tests/fuzz/CMakeLists.txt (the fuzz build) and tests/CMakeLists.txt (the bounded runs).
set(RFDI_FUZZ_HARNESSES config_text config_set config_fault config_mismatch wire mcap)
