#include "common/sim/estimators.h"

namespace rfdi {

Estimators::Estimators(const RobotModel& model, const SystemParams& p)
    : detector_(model, p.detector),
      identifier_(model, p.identifier, p.identifier_always_on),
      supervisor_(model, p.supervisor),
      schedule_(p.supervisor.latency_steps) {}

}  // namespace rfdi
