// --trace: every step of a run as CSV (rfdi sim writes it in process, the recorder from the
// topics), an OutputFile (output.h): a regular file is written through a temporary file renamed
// into place when the run completes (an interrupted run leaves no half-written trace); a fifo or
// a device gets the rows as they come.
#pragma once

#include <memory>
#include <string>

#include "common/fdi/detector.h"
#include "common/fdi/identifier.h"
#include "common/report/output.h"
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
  // Opens the output (throws std::runtime_error naming the path) and writes the header.
  TraceWriter(const std::string& path, int n);
  ~TraceWriter();
  TraceWriter(const TraceWriter&) = delete;
  TraceWriter& operator=(const TraceWriter&) = delete;

  void write(const TraceRow& v);
  // Flushes and commits the output (a regular file renamed into place); throws
  // std::runtime_error on failure.
  void finish();

 private:
  OutputFile out_;
  FILE* f_;
  int n_;
};

}  // namespace rfdi
