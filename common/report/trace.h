// --trace: every step of a run as CSV (rfdi sim writes it in process, the recorder from the
// topics), written through a temporary file renamed into place when
// the run completes (an interrupted run leaves no half-written trace).
#pragma once

#include <cstdio>
#include <string>

#include "common/fdi/detector.h"
#include "common/fdi/identifier.h"
#include "common/supervise/classifier.h"
#include "common/util/samples.h"

namespace rfdi {

// One step of a run as the trace shows it; `classes` holds the current class of each joint.
struct TraceRow {
  const JointSample& sample;
  const PlantTruth& truth;
  const TorqueCommand& command;
  const DetectorResult& detection;
  const Signature& signature;
  const FaultClass* classes;
};

class TraceWriter {
 public:
  TraceWriter(std::string path, int n);
  ~TraceWriter();
  TraceWriter(const TraceWriter&) = delete;
  TraceWriter& operator=(const TraceWriter&) = delete;

  void write(const TraceRow& v);
  // Flushes and renames the file into place; throws std::runtime_error on failure.
  void finish();

 private:
  std::string path_, tmp_;
  int n_;
  FILE* f_ = nullptr;
};

}  // namespace rfdi
