// What the configuration harnesses share: a builder from the built-in defaults (parsed once and
// copied for every input), the input cut into lines (one flag each), and the checks that hold
// whatever the input: build() either throws ConfigError or returns parameters a run can use. Any
// other exception escapes, and libFuzzer reports it as a crash.
#pragma once

#include <google/protobuf/stubs/logging.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/config/config.h"

namespace rfdi::fuzz {

// Protobuf's parser also logs what it rejects; the errors that matter are ConfigError's.
inline void quiet() { google::protobuf::SetLogHandler(nullptr); }

inline const ConfigBuilder& defaults() {
  static const ConfigBuilder b;
  return b;
}

// At most `max` lines, each one flag's value.
inline std::vector<std::string> lines(const uint8_t* data, size_t size, size_t max) {
  std::vector<std::string> out(1);
  for (size_t i = 0; i < size; ++i) {
    if (data[i] != '\n') {
      out.back() += static_cast<char>(data[i]);
    } else if (out.size() < max) {
      out.emplace_back();
    } else {
      break;
    }
  }
  return out;
}

inline void require(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "accepted configuration breaks: %s\n", what);
  std::abort();
}

// Builds; an accepted configuration must describe a run.
inline void build(const ConfigBuilder& b) {
  try {
    const SystemParams p = b.build();
    require(std::isfinite(p.dt) && p.dt > 0, "dt > 0");
    require(std::isfinite(p.duration_s) && p.duration_s > 0, "duration_s > 0");
    require(p.steps >= 1, "at least one step");
    require(p.controller.kp.size() >= 1 && p.controller.kp.size() <= kMaxJoints, "1..7 joints");
  } catch (const ConfigError&) {
  }
}

// One harness of a command-line flag: each line of the input given to `add` (one flag's value,
// at most 8), then build(). A ConfigError from a flag ends the input, as it ends `rfdi`.
template <typename Add>
int flags_input(const uint8_t* data, size_t size, Add&& add) {
  ConfigBuilder b = defaults();
  try {
    for (const std::string& line : lines(data, size, 8)) add(b, line);
  } catch (const ConfigError&) {
    return 0;
  }
  build(b);
  return 0;
}

}  // namespace rfdi::fuzz
