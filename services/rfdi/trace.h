// --trace: every step of a run as CSV, written through a temporary file renamed into place when
// the run completes (an interrupted run leaves no half-written trace).
#pragma once

#include <cstdio>
#include <string>

#include "common/sim/simulation.h"

namespace rfdi {

class TraceWriter {
 public:
  TraceWriter(std::string path, int n);
  ~TraceWriter();
  TraceWriter(const TraceWriter&) = delete;
  TraceWriter& operator=(const TraceWriter&) = delete;

  void write(const StepView& v);
  // Flushes and renames the file into place; throws std::runtime_error on failure.
  void finish();

 private:
  std::string path_, tmp_;
  int n_;
  FILE* f_ = nullptr;
};

}  // namespace rfdi
