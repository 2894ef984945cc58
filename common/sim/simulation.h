// A whole scenario in one process (mode "sim"): plant, controller, detector, identifier and
// supervisor stepped in the order the distributed system runs them, with the supervisor's
// commands taking effect at their declared step k + L (the estimator side: estimators.h, which
// `rfdi replay` feeds from a recording). Deterministic for a given SystemParams.
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "common/config/system_params.h"
#include "common/rules/command_schedule.h"
#include "common/sim/estimators.h"
#include "common/sim/evaluator.h"

namespace rfdi {

// The estimators' model (controller, detector, identifier, supervisor) and the plant's true robot
// of a configuration, with the Coulomb friction each is configured to use.
[[nodiscard]] std::unique_ptr<RobotModel> make_estimator_model(const SystemParams& p);
[[nodiscard]] std::unique_ptr<RobotModel> make_plant_robot(const SystemParams& p);

// Everything one step produced, for traces and tests.
struct StepView {
  const JointSample& sample;
  const PlantTruth& truth;
  const TorqueCommand& command;
  const DetectorResult& detection;
  const Signature& signature;
  const Supervisor& supervisor;
  const SupervisorStep& supervised;  // what the supervisor's step produced (its new events)
};

class Simulation {
 public:
  explicit Simulation(const SystemParams& params);

  // Runs one step; false once the run is complete.
  bool step();
  // Runs to the end; `on_step` (optional) sees every step.
  void run(const std::function<void(const StepView&)>& on_step = {});

  [[nodiscard]] int64_t steps_done() const { return k_; }
  [[nodiscard]] const SystemParams& params() const { return p_; }
  [[nodiscard]] const Evaluator& evaluator() const { return eval_; }
  [[nodiscard]] const Supervisor& supervisor() const { return est_->supervisor(); }
  [[nodiscard]] const Plant& plant() const { return *plant_; }
  [[nodiscard]] const Controller& controller() const { return *controller_; }
  [[nodiscard]] const Identifier& identifier() const { return est_->identifier(); }
  [[nodiscard]] const Estimators& estimators() const { return *est_; }

 private:
  bool step_impl(const std::function<void(const StepView&)>* on_step);

  SystemParams p_;
  std::unique_ptr<RobotModel> model_;
  std::unique_ptr<Plant> plant_;
  std::unique_ptr<Controller> controller_;
  std::unique_ptr<Estimators> est_;
  CommandWatchdog watchdog_{1};
  TorqueCommand cmd_;
  Evaluator eval_;
  int64_t k_ = 0;
};

}  // namespace rfdi
