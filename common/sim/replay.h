// `rfdi replay`'s core: the estimator side (estimators.h: detector, identifier, supervisor, the
// command schedule) run over a recorded run's measurements, with settings of its own, and scored
// by the Evaluator against the recorded truth exactly as the run was scored. No I/O and no DDS
// here: common/record/replay_reader.h reads the steps from a recording.
//
// What a replay can and cannot do: the estimators see exactly the samples the run's estimators
// saw, so with the run's own settings they decide exactly as they did and the report is the
// run's, bit for bit. With other settings the detector, identifier and supervisor decide anew,
// but the arm moved as the run's decisions made it. When the run applied responses
// (supervisor.apply_responses) or the replay would, a replayed decision that differs from the
// recorded one (a command issued at another step or with another content, or none) means the
// measurements from the step it would have taken effect no longer follow from the replay's
// decisions: Divergence says from where, and how many of the replayed steps that concerns.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "common/config/system_params.h"
#include "common/sim/estimators.h"
#include "common/sim/evaluator.h"

namespace rfdi {

// One step of a recording: what the plant measured (rfdi/plant/state), its truth (rfdi/plant/
// truth) and what the controller answered (rfdi/control/torque: the command, the reference it
// tracked, the joint actions and stop in force).
struct RecordedStep {
  JointSample sample;
  PlantTruth truth;
  TorqueCommand cmd;
  Vec q_ref;
  AccommodationCommand in_force;  // its joint actions and stop (what the torque topic carries)
  // The run's own residual and signature of this step, where recorded: the replay's are compared
  // with them (equal, bit for bit, when the settings are the run's).
  bool has_residual = false, has_signature = false;
  Vec eps;
  Signature signature;
};

// Steps at which the replay's residual and signature were compared with the recorded ones, and
// how many were equal bit for bit.
struct OutputMatch {
  int64_t residuals = 0, residuals_equal = 0;
  int64_t signatures = 0, signatures_equal = 0;
};

// A command as issued: its number, the step it was decided at, and the command.
struct IssuedCommand {
  uint32_t seq = 0;
  int64_t decided_step = 0;
  AccommodationCommand cmd;
};

// Whether two commands ask the same of the n joints, from the same step.
[[nodiscard]] bool same_command(const AccommodationCommand& a, const AccommodationCommand& b, int n);

// Where the replay's decisions part from the recorded run's.
struct Divergence {
  // The first command in which the two differ (0: none): its number, and the step each side
  // decided it at and it would take effect (-1 where that side has no such command).
  uint32_t command = 0;
  int64_t recorded_decided = -1, recorded_effective = -1;
  int64_t replayed_decided = -1, replayed_effective = -1;
  // The first step at which the joint actions or stop in force differ between the recording
  // (its torque samples) and the replay's own commands (-1: never), e.g. a controller's safe stop.
  int64_t in_force_step = -1;
  // The first step whose measurements no longer follow from the replay's decisions (the earlier
  // of the divergent command's effect and in_force_step; -1: none), and the replayed steps from
  // it on.
  int64_t from_step = -1;
  int64_t steps = 0;
  [[nodiscard]] bool diverged() const { return from_step >= 0; }
};

// The view of one replayed step, for traces and meters.
struct ReplayStepView {
  const RecordedStep& recorded;
  const DetectorResult& detection;
  const Signature& signature;
  const Supervisor& supervisor;
  const Detector& detector;
};

class Replay {
 public:
  // `p`: the replay's settings (the recording's, with the estimators' changed or not).
  explicit Replay(const SystemParams& p);

  // A fault injected while the run ran (rfdi/plant/injected): scored from now on.
  void add_fault(const FaultSpec& f) { eval_.add_fault(f); }
  // One recorded step, in order (a gap in k restarts the estimators' filters, as in the
  // services). Returns what the replay made of it.
  ReplayStepView step(const RecordedStep& r);
  // The recorded run's commands (rfdi/supervisor/accommodation) decided up to step `last_k`,
  // compared with the replay's: the divergence. Call once the last step is replayed.
  [[nodiscard]] Divergence divergence(const std::vector<IssuedCommand>& recorded) const;
  // An operator's acknowledgement (rfdi/operator/ack); false if the replay has no such alert.
  bool acknowledge(uint64_t id) { return est_->supervisor().acknowledge(id); }

  [[nodiscard]] const SystemParams& params() const { return p_; }
  [[nodiscard]] const Evaluator& evaluator() const { return eval_; }
  [[nodiscard]] const Estimators& estimators() const { return *est_; }
  [[nodiscard]] const std::vector<IssuedCommand>& commands() const { return commands_; }
  [[nodiscard]] int64_t steps_replayed() const { return replayed_; }
  [[nodiscard]] int64_t last_step() const { return last_k_; }
  [[nodiscard]] const OutputMatch& outputs() const { return match_; }

 private:
  void compare(const RecordedStep& r);

  SystemParams p_;
  int n_;
  std::unique_ptr<RobotModel> model_;
  std::unique_ptr<Estimators> est_;
  Evaluator eval_;
  AccommodationCommand in_force_;  // the replay's own commands in force (what its controller would hold)
  std::vector<IssuedCommand> commands_;
  Reference ref_;
  int64_t replayed_ = 0, last_k_ = -1, in_force_step_ = -1;
  std::vector<int64_t> steps_at_;  // k of every replayed step, for Divergence::steps
  OutputMatch match_;
};

}  // namespace rfdi
