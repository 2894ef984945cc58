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

Simulation::Simulation(const SystemParams& params) : p_(params), eval_(p_) {
  model_ = make_estimator_model(p_);
  plant_ = std::make_unique<Plant>(make_plant_robot(p_), p_.plant);
  controller_ = std::make_unique<Controller>(*model_, p_.controller);
  detector_ = std::make_unique<Detector>(*model_, p_.detector);
  identifier_ = make_identifier(*model_, p_.identifier);
  supervisor_ = std::make_unique<Supervisor>(*model_, p_.supervisor);
  pending_.reserve(16);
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
  const DetectorResult& det = detector_->step(s);
  bool any_new = false;
  for (int i = 0; i < plant_->dof(); ++i) any_new |= det.new_detection[i];
  if (!identifier_->started() && (p_.identifier_always_on || any_new)) identifier_->start(s);
  const Signature& sig = identifier_->step(s);
  const SupervisorStep& sup = supervisor_->step(s, det, sig);
  if (sup.command) pending_.push_back(*sup.command);
  // Commands take effect at their declared step (in lockstep the controller waits for the
  // supervisor to have processed step k - L, so it knows exactly these).
  for (size_t i = 0; i < pending_.size();) {
    if (pending_[i].apply_step <= s.k) {
      controller_->set_accommodation(pending_[i]);
      pending_.erase(pending_.begin() + static_cast<std::ptrdiff_t>(i));
    } else {
      ++i;
    }
  }
  const TorqueCommand& cmd = controller_->step(s);
  eval_.add(s, plant_->truth(), controller_->reference(), det, sig, supervisor_->responses(),
            controller_->accommodation());
  if (on_step != nullptr) {
    (*on_step)(StepView{s, plant_->truth(), cmd, det, sig, *supervisor_});
  }
  plant_->step(cmd);
  ++k_;
  return k_ < p_.steps;
}

}  // namespace rfdi
