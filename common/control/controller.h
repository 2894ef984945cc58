// PD control with feedforward desired acceleration (seed section V.B), tracking
// q_d = A sin(phi) on every joint with phi' = w * s (seed eq. 27 for A = 0.8, w = 1, s = 1):
//
//   tau = M(q) q_d'' + Kp (q_d - q) + Kd (q_d' - q'),   clamped to the actuator limits.
//
// The time scale s carries out two responses: a derate lowers it toward its target at a bounded
// rate; a controlled stop brings it to 0 in stop_time_s, so the trajectory, its velocity and its
// acceleration all come to rest smoothly and the joints are held where they stop (power on).
// Braked, cut and powered-off joints get no torque and are left out of the feedforward.
//
// Time is an argument: step() takes the sample's t. step() allocates nothing.
#pragma once

#include <cmath>

#include "common/control/accommodation.h"
#include "common/model/robot_model.h"
#include "common/util/samples.h"

namespace rfdi {

// No defaults: unset (NaN, empty) until the configuration sets it (rfdi::default_params()).
struct ControllerParams {
  double dt = NAN;
  Vec kp, kd, torque_limit;
  double amplitude = NAN;        // rad
  double frequency = NAN;        // rad/s
  double stop_time_s = NAN;
  double time_scale_rate = NAN;  // 1/s
};

// The reference of one step.
struct Reference {
  Vec q, dq, ddq;
};

class Controller {
 public:
  // `model` is the estimators' model (not the plant's truth); it must outlive the controller.
  Controller(const RobotModel& model, ControllerParams params);

  // Sets the accommodation in force from now on.
  void set_accommodation(const AccommodationCommand& cmd);
  [[nodiscard]] const AccommodationCommand& accommodation() const { return acc_; }

  // Computes the command that answers sample `s`. Called every step, no allocation.
  [[nodiscard]] const TorqueCommand& step(const JointSample& s);

  [[nodiscard]] const Reference& reference() const { return ref_; }
  [[nodiscard]] double time_scale() const { return scale_; }
  // Time at which a controlled stop brought the time scale to 0, or < 0.
  [[nodiscard]] double stopped_at() const { return stopped_at_; }

 private:
  const RobotModel& model_;
  ControllerParams p_;
  int n_;
  AccommodationCommand acc_;
  double phase_ = 0.0;
  double scale_ = 1.0;
  double stop_rate_ = 0.0;   // 1/s, fixed when a stop begins
  double stopped_at_ = -1.0;
  Reference ref_;
  TorqueCommand out_;
};

}  // namespace rfdi
