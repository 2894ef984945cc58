// The estimator side of one step: the detector, the identifier and the supervisor, stepped in the
// order the services answer one another, with the supervisor's commands scheduled to take effect
// at their declared step k + L (common/rules/command_schedule.h). One copy of these rules for the
// in-process simulation (simulation.h), which feeds it the plant's samples, and `rfdi replay`
// (replay.h), which feeds it a recording's. Deterministic for a given SystemParams and samples.
#pragma once

#include <cstdint>

#include "common/config/system_params.h"
#include "common/rules/command_schedule.h"

namespace rfdi {

class Estimators {
 public:
  // `model`: the estimators' model (make_estimator_model); it must outlive this.
  Estimators(const RobotModel& model, const SystemParams& p);
  Estimators(const Estimators&) = delete;
  Estimators& operator=(const Estimators&) = delete;

  // Sample k through the detector, the identifier and the supervisor. A command the supervisor
  // issued is scheduled; then apply(cmd) is called for every command in force by step k, in the
  // order issued (the controller applies them before it answers sample k). No allocation but
  // the supervisor's on events.
  template <typename F>
  void step(const JointSample& s, F&& apply) {
    det_ = &detector_.step(s);
    sig_ = &identifier_.step(s, *det_);
    sup_ = &supervisor_.step(s, *det_, *sig_);
    if (sup_->command) (void)schedule_.add(++issued_, *sup_->command);
    schedule_.apply_due(s.k, [&](uint32_t, const AccommodationCommand& c) { apply(c); });
  }

  // The last step's outputs (valid after the first step()).
  [[nodiscard]] const DetectorResult& detection() const { return *det_; }
  [[nodiscard]] const Signature& signature() const { return *sig_; }
  [[nodiscard]] const SupervisorStep& supervised() const { return *sup_; }

  [[nodiscard]] const Detector& detector() const { return detector_; }
  [[nodiscard]] const Identifier& identifier() const { return identifier_.identifier(); }
  [[nodiscard]] const Supervisor& supervisor() const { return supervisor_; }
  [[nodiscard]] Supervisor& supervisor() { return supervisor_; }
  // Commands the supervisor issued so far (numbered 1, 2, ... as the supervisor service does).
  [[nodiscard]] uint32_t issued() const { return issued_; }

 private:
  Detector detector_;
  IdentifierStage identifier_;
  Supervisor supervisor_;
  CommandSchedule schedule_;
  uint32_t issued_ = 0;
  const DetectorResult* det_ = nullptr;
  const Signature* sig_ = nullptr;
  const SupervisorStep* sup_ = nullptr;
};

}  // namespace rfdi
