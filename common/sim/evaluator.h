// Scores a run against the plant's truth: detections and their delays, false alarms,
// identification error in torque space, tracking error, and what each applied response achieved.
// Fed one step at a time from data the recorder also sees (truth, samples, outputs), so the
// in-process simulation and the distributed system are scored by the same code.
#pragma once

#include <string>
#include <vector>

#include "common/config/system_params.h"
#include "common/control/controller.h"
#include "common/supervise/supervisor.h"

namespace rfdi {

struct DetectionRecord {
  int joint = 0;
  double t = 0.0;
  double delay_ms = 0.0;
  bool false_alarm = false;
};

struct IdentificationRecord {
  int joint = 0;
  double from = 0.0, to = 0.0;
  double sum_err2 = 0.0, sum_fault2 = 0.0;
  int64_t samples = 0;
};

struct ResponseOutcome {
  int response_index = 0;
  double t_apply = 0.0;
  double end = 0.0;          // the next response or the end of the run
  bool stops = false;        // the arm is to come to rest
  double time_to_rest = -1;  // s after t_apply; < 0 if it never did
  JointMask healthy{};
  Vec sum_track2;
  std::array<int64_t, kMaxJoints> healthy_samples{};
  int64_t samples = 0;
};

class Evaluator {
 public:
  explicit Evaluator(const SystemParams& p);

  // A fault injected while running (rfdi/plant/injected): scored from now on like a configured
  // one (it also ends the identification windows open on its onset). Call before the steps it
  // affects are added.
  void add_fault(const FaultSpec& f);
  // The configured faults, then the injected ones.
  [[nodiscard]] const std::vector<FaultSpec>& faults() const { return faults_; }

  // One step. `ref` is the controller's reference at this step. No allocation but on events.
  void add(const JointSample& s, const PlantTruth& truth, const Reference& ref,
           const DetectorResult& det, const Signature& sig,
           const std::vector<Response>& responses, const AccommodationCommand& in_force);

  [[nodiscard]] const std::vector<DetectionRecord>& detections() const { return detections_; }
  [[nodiscard]] const std::vector<IdentificationRecord>& identification() const { return ident_; }
  [[nodiscard]] const std::vector<ResponseOutcome>& outcomes() const { return outcomes_; }
  [[nodiscard]] Vec tracking_rms() const;

 private:
  const SystemParams& p_;
  int n_;
  std::vector<FaultSpec> faults_;
  std::vector<DetectionRecord> detections_;
  std::vector<IdentificationRecord> ident_;
  std::vector<int> ident_of_joint_;
  std::vector<ResponseOutcome> outcomes_;
  size_t responses_seen_ = 0;
  Vec sum_track2_;
  int64_t samples_ = 0;
};

}  // namespace rfdi
