#include "common/record/sim_recording.h"

#include <cmath>

#include "common/dds/names.h"
#include "common/dds/translate.h"

namespace rfdi::record {

SimRecorder::SimRecorder(Writer& w, const SystemParams& p)
    : w_(w), p_(p), n_(static_cast<int>(p.plant.q0.size())) {}

void SimRecorder::step(const StepView& v, const Simulation& sim) {
  const JointSample& s = v.sample;
  t_ns_ = static_cast<uint64_t>(std::llround(s.t * 1e9));
  last_ns_ = t_ns_;
  // The plant (services/plant): state and truth of step k.
  dds::to_msg(s, state_);
  put(state_, Channel::kState);
  dds::to_msg(v.truth, truth_);
  put(truth_, Channel::kTruth);
  // The detector (services/detector): the residual, then an event per newly detected joint.
  dds::to_msg(v.detection, p_.detector.mu, residual_);
  put(residual_, Channel::kResidual);
  for (int i = 0; i < n_; ++i) {
    if (!v.detection.new_detection[i]) continue;
    msg::FaultDetection d;
    dds::to_msg(dds::DetectionEvent{i, s.k, s.t, v.detection.dead_zone[i], p_.detector.mu[i]}, d);
    put(d, Channel::kDetection);
  }
  // The identifier (services/identifier).
  dds::to_msg(v.signature, sim.identifier().method(), signature_);
  put(signature_, Channel::kSignature);
  // The supervisor (services/supervisor): the step's new diagnoses and alerts, its command, then
  // its status counting them.
  const Supervisor& sup = v.supervisor;
  for (; diagnoses_ < sup.diagnoses().size(); ++diagnoses_) {
    msg::FaultDiagnosis m;
    dds::to_msg(sup.diagnoses()[diagnoses_], static_cast<uint32_t>(diagnoses_), m);
    put(m, Channel::kDiagnosis);
  }
  for (; alerts_ < sup.alerts().size(); ++alerts_) {
    dds::AlertEvent e;
    e.alert = sup.alerts()[alerts_];
    if (e.alert.response_index >= 0) e.response = sup.responses()[e.alert.response_index];
    e.source = dds::service::kSupervisor;
    msg::Alert m;
    dds::to_msg(e, m);
    put(m, Channel::kAlert);
  }
  if (v.supervised.command) {
    dds::AccommodationEvent e;
    e.seq = ++commands_;
    e.decided_step = s.k;
    e.cmd = *v.supervised.command;
    e.reason = sup.alerts().empty() ? std::string() : sup.alerts().back().text;
    msg::AccommodationCommand m;
    dds::to_msg(e, n_, m);
    put(m, Channel::kAccommodation);
  }
  dds::to_msg(dds::SupervisorProgress{s.k, static_cast<uint32_t>(sup.diagnoses().size()),
                                      static_cast<uint32_t>(sup.alerts().size()), commands_},
              status_);
  put(status_, Channel::kStatus);
  // The controller (services/controller): the torque answering state k.
  torque_step_.cmd = v.command;
  torque_step_.q_ref = sim.controller().reference().q;
  torque_step_.in_force = sim.controller().accommodation();
  dds::to_msg(torque_step_, torque_);
  put(torque_, Channel::kTorque);
}

}  // namespace rfdi::record
