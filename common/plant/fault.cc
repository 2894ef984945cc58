#include "common/plant/fault.h"

namespace rfdi {

std::string_view fault_type_name(FaultType t) {
  switch (t) {
    case FaultType::kFreeSwinging: return "free_swinging";
    case FaultType::kLocked: return "locked";
    case FaultType::kRamp: return "ramp";
    case FaultType::kSaturated: return "saturated";
  }
  return "?";
}

std::optional<FaultType> parse_fault_type(std::string_view name) {
  for (FaultType t : {FaultType::kFreeSwinging, FaultType::kLocked, FaultType::kRamp,
                      FaultType::kSaturated}) {
    if (fault_type_name(t) == name) return t;
  }
  return std::nullopt;
}

}  // namespace rfdi
