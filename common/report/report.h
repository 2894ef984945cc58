// The run report (JSON, report_version 1): a fixed schema, built from the evaluator
// and the supervisor's history. Key order is fixed, numbers are printed exactly, so two runs of
// the same scenario and seed give byte-identical reports apart from "timing".
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/config/system_params.h"
#include "common/report/output.h"
#include "common/sim/evaluator.h"
#include "common/supervise/supervisor.h"

namespace rfdi {

using Json = nlohmann::ordered_json;

struct Timing {
  double wall_s = 0.0;
  double simulated_s = 0.0;
  // The distributed modes add the plant's step statistics and whatever else they measured
  // (an object merged into "timing"); null in sim.
  nlohmann::ordered_json extra;
};

[[nodiscard]] Json make_report(const SystemParams& p, const std::string& mode,
                               int64_t steps, const Evaluator& eval, const SupervisorRecord& sup,
                               IdentifierMethod method, const Timing& timing);

}  // namespace rfdi
