// What the supervisor asks of the controller (rfdi/supervisor/accommodation; README "How it
// works", the staged responses).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "common/util/types.h"

namespace rfdi {

// What the controller does with one joint.
enum class JointAction : uint8_t {
  kTrack,   // follow the trajectory
  kCut,     // command no torque (a locked joint: go on with the others)
  kBrake,   // command no torque, engage the brake
  kCutBrake, // power the actuator off and engage the brake (a runaway actuator)
  kProbe    // command probe_torque, brake off (the supervisor's active test of a held joint)
};

[[nodiscard]] std::string_view joint_action_name(JointAction a);

// The whole command in force from step `apply_step` on. Commands are cumulative in effect: the
// supervisor always sends the complete state it wants (every joint, the time scale).
struct AccommodationCommand {
  int64_t apply_step = 0;
  std::array<JointAction, kMaxJoints> joint{};  // all kTrack
  // The torque a kProbe joint is commanded, N*m (0 for every other joint).
  std::array<double, kMaxJoints> probe_torque{};
  // Target trajectory time scale in (0, 1]; a derate lowers it.
  double time_scale = 1.0;
  // Bring every tracking joint to rest and hold it there.
  bool stop = false;
};

}  // namespace rfdi
