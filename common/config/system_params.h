// Everything a run needs, as plain structs: what the configuration loader produces from the
// protobuf schema and what the simulation and the services consume. No protobuf here.
#pragma once

#include <cstdint>
#include <string>

#include "common/control/controller.h"
#include "common/fdi/detector.h"
#include "common/fdi/identifier.h"
#include "common/model/robot_model.h"
#include "common/plant/plant.h"
#include "common/supervise/supervisor.h"

namespace rfdi {

struct SystemParams {
  std::string scenario;
  double duration_s = 60.0;
  double dt = 0.001;
  uint64_t seed = 1;
  int64_t steps = 60000;

  Wam2Params model;         // what every estimator and the controller use
  Wam2Params truth;         // the plant's robot (model x mismatch)
  bool plant_ideal = false; // the plant uses exactly the model (sgn friction)
  double coulomb_smoothing = 0.002;        // the plant's
  double model_coulomb_smoothing = 0.0;    // the estimators'; 0 = sgn
  PlantParams plant;
  ControllerParams controller;
  DetectorParams detector;
  IdentifierParams identifier;
  bool identifier_always_on = false;
  SupervisorParams supervisor;

  std::string mode = "lockstep";  // "lockstep" or "realtime" (the services; rfdi sim ignores it)
  int command_miss_limit = 20;    // realtime: consecutive missed commands before the plant brakes
  int dds_domain = 0;
  std::string dds_profile_file;
  double heartbeat_period_s = 0.01;
  double service_timeout_s = 0.05;
};

}  // namespace rfdi
