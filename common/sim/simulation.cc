#include "common/sim/simulation.h"

namespace rfdi {

std::unique_ptr<RobotModel> make_estimator_model(const SystemParams& p) {
  auto m = std::make_unique<Wam2Model>(p.model);
  if (p.model_coulomb_smoothing > 0) {
    m->set_coulomb_model(CoulombModel::kSmooth, p.model_coulomb_smoothing);
  }
  return m;
}

std::unique_ptr<RobotModel> make_plant_robot(const SystemParams& p) {
  auto m = std::make_unique<Wam2Model>(p.truth);
  if (!p.plant_ideal) m->set_coulomb_model(CoulombModel::kSmooth, p.coulomb_smoothing);
  return m;
}

Simulation::Simulation(const SystemParams& params)
    : p_(params), eval_(p_) {
  model_ = make_estimator_model(p_);
  plant_ = std::make_unique<Plant>(make_plant_robot(p_), p_.plant);
  controller_ = std::make_unique<Controller>(*model_, p_.controller);
  est_ = std::make_unique<Estimators>(*model_, p_);
}

bool Simulation::step() { return step_impl(nullptr); }

void Simulation::run(const std::function<void(const StepView&)>& on_step) {
  const auto* cb = on_step ? &on_step : nullptr;
  while (step_impl(cb)) {
  }
}

bool Simulation::step_impl(const std::function<void(const StepView&)>* on_step) {
  if (k_ >= p_.steps) return false;
  const JointSample& s = plant_->sample();
  // Commands take effect at their declared step, as the controller service applies them (in
  // lockstep it waits for the supervisor to have processed step k - L, so it knows exactly these).
  est_->step(s, [&](const AccommodationCommand& c) { controller_->set_accommodation(c); });
  const DetectorResult& det = est_->detection();
  const Signature& sig = est_->signature();
  const SupervisorStep& sup = est_->supervised();
  TorqueCommand& cmd = cmd_;
  cmd = controller_->step(s);
  // In one process every command arrives: the watchdog never trips, but the rule is the plant's.
  if (watchdog_.step(true, s.k)) watchdog_.enforce(cmd, plant_->dof());
  eval_.add(s, plant_->truth(), controller_->reference(), det, sig, est_->supervisor().responses(),
            controller_->accommodation());
  if (on_step != nullptr) {
    (*on_step)(StepView{s, plant_->truth(), cmd, det, sig, est_->supervisor(), sup});
  }
  plant_->step(cmd);
  ++k_;
  return k_ < p_.steps;
}

}  // namespace rfdi
