// libFuzzer: `--model-mismatch NAME=FACTOR` (ConfigBuilder::add_mismatch), one per line, at most
// 8, then build().
#include "tests/fuzz/config_fuzz.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rfdi::fuzz::quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  rfdi::ConfigBuilder b = rfdi::fuzz::defaults();
  try {
    for (const std::string& line : rfdi::fuzz::lines(data, size, 8)) b.add_mismatch(line);
  } catch (const rfdi::ConfigError&) {
    return 0;
  }
  rfdi::fuzz::build(b);
  return 0;
}
