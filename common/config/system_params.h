// Everything a run needs, as plain structs: what the configuration loader produces from the
// protobuf schema and what the simulation and the services consume. No protobuf here.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "common/control/controller.h"
#include "common/fdi/detector.h"
#include "common/fdi/identifier.h"
#include "common/model/robot_model.h"
#include "common/plant/plant.h"
#include "common/supervise/supervisor.h"

namespace rfdi {

// How the services run (rfdi sim ignores it). Lockstep: the plant waits for every step's answer,
// so a run equals rfdi sim's; realtime: the plant is paced by the clock at 1/dt.
enum class RunMode : uint8_t { kLockstep, kRealtime };
inline constexpr std::array<RunMode, 2> kRunModes = {RunMode::kLockstep, RunMode::kRealtime};
[[nodiscard]] constexpr const char* run_mode_name(RunMode m) {
  switch (m) {
    case RunMode::kLockstep: return "lockstep";
    case RunMode::kRealtime: return "realtime";
  }
  return "?";
}
// The mode named `name`; false if there is none.
[[nodiscard]] inline bool parse_run_mode(const std::string& name, RunMode& out) {
  for (RunMode m : kRunModes) {
    if (name == run_mode_name(m)) {
      out = m;
      return true;
    }
  }
  return false;
}

// Built only by ConfigBuilder::build() (or rfdi::default_params()): no member holds a default of
// its own (NaN, -1, empty until set), so deploy/config/defaults.pbtxt is the one copy.
// realtime { } of the configuration (common/util/realtime.h applies it).
struct RealtimeParams {
  bool fifo = false;  // SCHED_FIFO at `priority`, else the normal class
  int priority = -1;
  bool lock_memory = false;
  bool lock_on_fault = false;  // MCL_ONFAULT
  int thread_stack_kib = -1;   // applied with lock_memory
  int loop_priority = -1;      // the plant's loop thread, with fifo
  int watch_priority = -1;     // the detector, identifier, supervisor and recorder, with fifo
  std::vector<int> cpus;        // the plant's and the controller's; empty: any
  std::vector<int> watch_cpus;  // the other services'; empty: any
};

struct SystemParams {
  std::string scenario;
  double duration_s = NAN;
  double dt = NAN;
  uint64_t seed = 0;
  int64_t steps = -1;

  Wam2Params model;         // what every estimator and the controller use
  Wam2Params truth;         // the plant's robot (model x mismatch)
  bool plant_ideal = false; // the plant uses exactly the model (sgn friction)
  double coulomb_smoothing = NAN;        // the plant's
  double model_coulomb_smoothing = NAN;  // the estimators'; 0 = sgn
  PlantParams plant;
  ControllerParams controller;
  DetectorParams detector;
  IdentifierParams identifier;
  bool identifier_always_on = false;
  SupervisorParams supervisor;

  RunMode mode = RunMode::kLockstep;
  int command_miss_limit = -1;  // realtime: consecutive missed commands before the plant brakes
  int dds_domain = -1;
  std::string dds_profile_file;
  std::string dds_security_dir;  // "" = no DDS Security
  double heartbeat_period_s = NAN;
  double streaming_heartbeat_period_s = NAN;  // while the stream the service's watcher reads flows
  double service_timeout_s = NAN;
  RealtimeParams realtime;  // the plant's and the controller's scheduling in realtime mode
};

}  // namespace rfdi
