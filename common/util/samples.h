// The data that passes between the roles of the system, one struct per topic of README
// "Topics", in Eigen form. In `rfdi sim` they are passed by reference; the DDS services translate
// them to and from their IDL types. Fixed capacity: copying one never allocates.
#pragma once

#include <array>
#include <cstdint>

#include "common/util/types.h"

namespace rfdi {

using JointMask = std::array<bool, kMaxJoints>;

// rfdi/plant/state: what the sensors measured at step k, and the torque applied over [k-1, k].
struct JointSample {
  int64_t k = 0;
  double t = 0.0;      // s, k * dt
  Vec q;               // measured joint positions, rad
  Vec dq;              // velocity estimate, rad/s
  Vec tau_applied;     // torque command in force over the last step, N*m
  JointMask braked{};  // the brake was engaged over the last step (the brake's own signal)
};

// Controller mode reported with each torque command.
enum class ControlMode : uint8_t { kTracking, kDerated, kStopping, kHolding };

// rfdi/control/torque: the answer to sample k, applied by the plant over [k, k+1].
struct TorqueCommand {
  int64_t k = 0;
  Vec tau;                       // N*m
  JointMask brake{};             // engage the joint brake
  JointMask power_off{};         // cut the actuator: it delivers no torque whatever the command
  ControlMode mode = ControlMode::kTracking;
  double time_scale = 1.0;       // trajectory time scale in force
};

// rfdi/plant/truth: evaluation only, never read by an estimator.
struct PlantTruth {
  int64_t k = 0;
  double t = 0.0;
  Vec q, dq, ddq;     // true state and acceleration at t
  Vec zeta;           // fault torque tau - tau_act, averaged over [k-1, k], N*m
  Vec zeta_bar;       // M^{-1}(q) zeta, rad/s^2: what the seed's signature estimates
  Vec brake_torque;   // torque of the brakes over [k-1, k], N*m
  JointMask fault_active{};
  JointMask held{};   // joint held still by a lock or an engaged brake
};

}  // namespace rfdi
