// `rfdi sim --record`: the in-process simulation's steps recorded as the distributed system's
// services publish them (recording.h), so that one reader reads both. Each step becomes, through
// the same translators (common/dds/translate.h) and in the order the services answer one
// another: rfdi/plant/state and truth; the detector's residual and a detection event per newly
// detected joint; the identifier's signature; the supervisor's new diagnoses, new alerts, its
// accommodation command if it issued one, and its status; the controller's torque (with the
// reference it tracked and the accommodation in force). Each at publish time = log time = the
// step's simulated time t = k * dt.
// The sim has no heartbeats, injections over DDS or acknowledgements: those channels stay empty.
// In lockstep the services publish exactly these samples (tests/system/recording_test.cc
// compares the two recordings channel by channel).
#pragma once

#include <cstdint>

#include "common/dds/translate.h"
#include "common/record/recording.h"
#include "common/sim/simulation.h"

namespace rfdi::record {

class SimRecorder {
 public:
  SimRecorder(Writer& w, const SystemParams& p);

  // One step (call it from Simulation::run's on_step with the simulation itself, which holds the
  // controller's reference and the identifier's method). Throws mcap::McapError on a write error.
  void step(const StepView& v, const Simulation& sim);

  // The simulated time of the last step recorded, ns (for the report's attachment).
  [[nodiscard]] uint64_t last_ns() const { return last_ns_; }

 private:
  template <typename M>
  void put(const M& m, Channel c) {
    w_.write(m, t_ns_, t_ns_, ++seq_[static_cast<size_t>(c) - 1]);
  }

  Writer& w_;
  const SystemParams& p_;
  int n_;
  uint64_t t_ns_ = 0, last_ns_ = 0;
  std::array<uint32_t, kChannels> seq_{};
  size_t diagnoses_ = 0, alerts_ = 0;
  uint32_t commands_ = 0;
  msg::JointState state_;
  msg::PlantTruth truth_;
  msg::TorqueCommand torque_;
  msg::Residual residual_;
  msg::FaultSignature signature_;
  msg::SupervisorStatus status_;
  dds::TorqueStep torque_step_;
};

}  // namespace rfdi::record
