// libFuzzer: `--fault SPEC` (ConfigBuilder::add_fault), one per line, at most 8, then build().
#include "tests/fuzz/config_fuzz.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rfdi::fuzz::quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return rfdi::fuzz::flags_input(data, size, [](rfdi::ConfigBuilder& b, const std::string& line) { b.add_fault(line); });
}
