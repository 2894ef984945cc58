// Actuator fault classes the plant can inject (seed eqs. 5-6, README "How it works").
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace rfdi {

enum class FaultType { kFreeSwinging, kLocked, kRamp, kSaturated };

// A fault on one joint from onset_s on. joint is 0-based here; people see joint + 1.
struct FaultSpec {
  int joint = 0;
  FaultType type = FaultType::kFreeSwinging;
  double onset_s = 0.0;
  double slope = 0.0;    // kRamp: gamma_0, N*m/s; tau_act = slope * (t - onset_s)
  double tau_max = 0.0;  // kSaturated: tau_act = clamp(tau, -tau_max, tau_max)
};

// "free_swinging", "locked", "ramp", "saturated": the names used in flags and reports.
[[nodiscard]] std::string_view fault_type_name(FaultType t);
[[nodiscard]] std::optional<FaultType> parse_fault_type(std::string_view name);

}  // namespace rfdi
