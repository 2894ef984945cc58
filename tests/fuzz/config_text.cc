// libFuzzer: a configuration file (ConfigBuilder::add_text, then build()).
#include "tests/fuzz/config_fuzz.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rfdi::fuzz::quiet();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  rfdi::ConfigBuilder b = rfdi::fuzz::defaults();
  try {
    b.add_text(std::string(reinterpret_cast<const char*>(data), size), "fuzz.pbtxt");
  } catch (const rfdi::ConfigError&) {
    return 0;
  }
  rfdi::fuzz::build(b);
  return 0;
}
