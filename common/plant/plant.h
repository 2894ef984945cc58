// The simulated robot: true dynamics, actuator faults, brakes and sensors (README "How it works").
//
// Integrates M q'' + N(q, q') = tau_act + tau_brake with Runge-Kutta sub-steps inside each control
// step (PlantIntegrator below), the command held constant over the step. The true robot is its own RobotModel (it may differ
// from the estimators' model and uses smooth Coulomb friction). Time is an argument: the plant
// never reads a clock; step k is at t = k * dt.
//
// Faults (seed eq. 6, with the ramp started at its onset):
//   free-swinging  tau_act = 0
//   ramp           tau_act = slope * (t - onset)
//   saturated      tau_act = clamp(tau, -tau_max, tau_max)
//   locked         the joint stops dead at the onset (an impulsive stop that conserves the other
//                  joints' momentum) and is held; zeta = tau - [M q'' + N] (seed eq. 5).
// The true zeta = tau - tau_act is reported on the truth, averaged over each step.
//
// Brakes: an engaged brake applies -clamp(damping * q', +-max_torque) and, once the joint is
// slower than hold_speed, holds it still until released. A joint whose actuator is powered off
// delivers no torque, whatever its fault.
//
// Sensors: encoder quantization (2 pi / (counts * gear ratio) per count), optional Gaussian noise
// in counts, velocity by backward difference filtered by a 2nd-order Butterworth low-pass; or
// `ideal`: the exact true state. All randomness comes from one seeded generator.
//
// step() allocates nothing for the two-joint WAM (its fast path); the general path, for other
// robot models, allocates its temporaries. Construction throws std::invalid_argument on bad
// parameters.
#pragma once

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "common/model/robot_model.h"
#include "common/plant/fault.h"
#include "common/util/samples.h"

namespace rfdi {

// The parameter structs hold no defaults: every member is unset (NaN, -1, empty) until the
// configuration sets it (deploy/config/defaults.pbtxt; rfdi::default_params() in
// common/config/config.h gives the configured defaults).
struct SensorParams {
  bool ideal = false;
  Vec quantum;            // rad per count [per joint]; 0 = no quantization
  Vec noise_std;          // rad [per joint]
  double velocity_cutoff_hz = NAN;
};

struct BrakeParams {
  Vec max_torque;         // N*m [per joint]
  double damping = NAN;   // N*m*s/rad
  double hold_speed = NAN;  // rad/s
};

// The sub-steps' explicit Runge-Kutta method: classical RK4 at `substeps` equal sub-steps, or
// Dormand-Prince 5(4) with sub-steps of dt / 2^m chosen by its error estimate against
// `tolerance`, none finer than dt / substeps (a power of two).
enum class PlantIntegrator { kUnset, kRk4, kDp5 };

struct PlantParams {
  double dt = NAN;
  PlantIntegrator integrator = PlantIntegrator::kUnset;
  int substeps = -1;
  // The adaptive method's local error per sub-step: rad of position, rad/s of velocity times dt.
  double tolerance = NAN;
  Vec q0, dq0;
  BrakeParams brake;
  SensorParams sensors;
  std::vector<FaultSpec> faults;
  uint64_t seed = 0;
};

// What the adaptive integrator did: sub-steps taken and taken again at half the length.
struct IntegratorStats {
  int64_t substeps = 0;
  int64_t rejected = 0;
};

class Plant {
 public:
  // `truth` is the true robot (already scaled by any mismatch, with its Coulomb model set).
  Plant(std::unique_ptr<RobotModel> truth, PlantParams params);

  [[nodiscard]] int dof() const { return n_; }
  // The sample of the current step k (what the state topic carries).
  [[nodiscard]] const JointSample& sample() const { return sample_; }
  [[nodiscard]] const PlantTruth& truth() const { return truth_; }
  [[nodiscard]] int64_t step_index() const { return k_; }
  [[nodiscard]] const IntegratorStats& integrator_stats() const { return stats_; }

  // Applies `cmd` over [k, k+1] and advances to step k+1. Called every step, no allocation.
  void step(const TorqueCommand& cmd);

  // Adds a fault while running (rfdi/plant/inject): it applies from its onset step, or from the
  // current step k (the next one simulated) if that onset has passed; the fault kept, with its
  // onset_s set to the step it applies from, is returned. Exactly as if it had been configured
  // with that onset. Throws std::invalid_argument on a joint out of range, a non-finite or
  // negative parameter, or more than kMaxFaults faults in all.
  const FaultSpec& inject(FaultSpec f);
  static constexpr size_t kMaxFaults = 64;

 private:
  struct Deriv {
    Vec dq, ddq, zeta, brake;
  };
  void derivative(double t, const Vec& q, const Vec& dq, Deriv& out) const;
  void actuator_torque(double t, Vec& tau_act) const;
  [[nodiscard]] double actuator_torque(double t, int i) const;
  [[nodiscard]] double brake_torque(int i, double dq_i) const;
  // The two-joint fast path (the WAM of eq. 26, Wam2Model::dynamics2_trig): the same integrator
  // with fixed-size 2x2 algebra and the constrained mass matrix solved in closed form. Chosen at
  // construction.
  struct Deriv2 {
    Eigen::Vector2d dq, ddq, zeta, brake;
  };
  // M and N at a state, with the cos and sin of q2 they came from.
  struct Dynamics2 {
    Eigen::Vector2d q, dq, N;
    Eigen::Matrix2d M;
    double c2 = 0, s2 = 0;
  };
  // From cache_ when the state is the one compute_truth_state() evaluated (bit for bit).
  [[nodiscard]] Dynamics2 dynamics2(const Eigen::Vector2d& q, const Eigen::Vector2d& dq);
  void derivative2(double t, const Eigen::Vector2d& dq, const Eigen::Matrix2d& M,
                   const Eigen::Vector2d& N, Deriv2& out) const;
  void integrate2(Vec& zeta_sum, Vec& brake_sum);
  void integrate(Vec& zeta_sum, Vec& brake_sum);
  template <class Trial, class Accept>
  void run_substeps(Trial&& trial, Accept&& accept);
  void hold_joint(int i);
  void update_holds(bool after_substep);
  void measure(bool first);
  void compute_truth_state();

  std::unique_ptr<RobotModel> robot_;
  PlantParams p_;
  int n_;
  int64_t k_ = 0;
  Vec q_, dq_;
  // Per step: the command in force and which faults are active.
  Vec tau_cmd_;
  JointMask brake_cmd_{}, power_off_{}, fault_active_{}, held_{}, locked_{};
  std::array<const FaultSpec*, kMaxJoints> joint_fault_{};  // the active fault of each joint
  std::vector<int64_t> onset_step_;

  // Sensors.
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  Vec q_meas_prev_;
  Vec vx1_, vx2_, vy1_, vy2_;  // biquad state per joint
  double b0_ = 0, b1_ = 0, b2_ = 0, a1_ = 0, a2_ = 0;

  JointSample sample_;
  PlantTruth truth_;
  // The stages of the general path.
  std::array<Deriv, 7> k_general_;
  int level_ = 0;  // the adaptive method's sub-steps are dt / 2^level_
  IntegratorStats stats_;
  bool fast2_ = false;
  const Wam2Model* wam_ = nullptr;  // the true robot, when it is the WAM (fast2_)
  Dynamics2 cache_;
  bool cache_valid_ = false;
};

}  // namespace rfdi
