#include "common/plant/plant.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace rfdi {
namespace {

// Solves M x = b with the joints in `held` constrained to x_i = 0: their rows and columns are
// replaced by the identity and their right-hand side by 0, which leaves the free rows exact.
void solve_constrained(Mat M, Vec b, const JointMask& held, Vec& x) {
  const Eigen::Index n = M.rows();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!held[i]) continue;
    M.row(i).setZero();
    M.col(i).setZero();
    M(i, i) = 1.0;
    b[i] = 0.0;
  }
  x = M.llt().solve(b);
}

// The same for two joints in closed form: M^{-1} = [M11 -M01; -M10 M00] / det M.
Eigen::Vector2d solve_constrained2(const Eigen::Matrix2d& M, const Eigen::Vector2d& b,
                                   const JointMask& held) {
  if (held[0] && held[1]) return Eigen::Vector2d::Zero();
  if (held[0]) return {0.0, b[1] / M(1, 1)};
  if (held[1]) return {b[0] / M(0, 0), 0.0};
  const double inv_det = 1.0 / (M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0));
  return {(M(1, 1) * b[0] - M(0, 1) * b[1]) * inv_det, (M(0, 0) * b[1] - M(1, 0) * b[0]) * inv_det};
}

}  // namespace

Plant::Plant(std::unique_ptr<RobotModel> truth, PlantParams params)
    : robot_(std::move(truth)), p_(std::move(params)), n_(robot_->dof()), rng_(p_.seed) {
  auto need = [&](const Vec& v, const char* what) {
    if (v.size() != n_) {
      throw std::invalid_argument(std::string("plant: ") + what + " has " +
                                  std::to_string(v.size()) + " values, expected " +
                                  std::to_string(n_));
    }
  };
  need(p_.q0, "q0");
  need(p_.dq0, "dq0");
  need(p_.brake.max_torque, "brake.max_torque");
  if (!p_.sensors.ideal) {
    need(p_.sensors.quantum, "sensor quantum");
    need(p_.sensors.noise_std, "sensor noise");
  }
  if (p_.dt <= 0 || p_.substeps < 1) throw std::invalid_argument("plant: dt and substeps > 0");
  if (p_.integrator == PlantIntegrator::kUnset) throw std::invalid_argument("plant: no integrator");
  if (p_.integrator == PlantIntegrator::kDp5 &&
      ((p_.substeps & (p_.substeps - 1)) != 0 || !(p_.tolerance > 0))) {
    throw std::invalid_argument("plant: dp5 needs substeps a power of two and a tolerance > 0");
  }
  if (p_.faults.size() > kMaxFaults) {
    throw std::invalid_argument("plant: more than " + std::to_string(kMaxFaults) + " faults");
  }
  // Room for injections: joint_fault_ points into this vector, which must never reallocate.
  p_.faults.reserve(kMaxFaults);
  onset_step_.reserve(kMaxFaults);
  for (const auto& f : p_.faults) {
    if (f.joint < 0 || f.joint >= n_) throw std::invalid_argument("plant: fault joint out of range");
    onset_step_.push_back(std::llround(f.onset_s / p_.dt));
  }
  q_ = p_.q0;
  dq_ = p_.dq0;
  tau_cmd_ = Vec::Zero(n_);
  for (Deriv& d : k_general_) d.dq = d.ddq = d.zeta = d.brake = Vec::Zero(n_);
  // Bilinear-transform Butterworth low-pass, prewarped at the cut-off.
  const double K = std::tan(M_PI * p_.sensors.velocity_cutoff_hz * p_.dt);
  const double norm = 1.0 / (1.0 + std::sqrt(2.0) * K + K * K);
  b0_ = K * K * norm;
  b1_ = 2.0 * b0_;
  b2_ = b0_;
  a1_ = 2.0 * (K * K - 1.0) * norm;
  a2_ = (1.0 - std::sqrt(2.0) * K + K * K) * norm;
  vx1_ = vx2_ = vy1_ = vy2_ = p_.dq0;  // start the filter in steady state on the true velocity
  wam_ = dynamic_cast<const Wam2Model*>(robot_.get());
  fast2_ = wam_ != nullptr;

  sample_.tau_applied = Vec::Zero(n_);
  truth_.zeta = truth_.zeta_bar = truth_.brake_torque = Vec::Zero(n_);
  update_holds(false);
  measure(/*first=*/true);
  compute_truth_state();
}

double Plant::actuator_torque(double t, int i) const {
  if (power_off_[i]) return 0.0;
  const FaultSpec* f = joint_fault_[i];
  if (f == nullptr) return tau_cmd_[i];
  switch (f->type) {
    case FaultType::kFreeSwinging: return 0.0;
    case FaultType::kRamp: return f->slope * (t - f->onset_s);
    case FaultType::kSaturated: return std::clamp(tau_cmd_[i], -f->tau_max, f->tau_max);
    case FaultType::kLocked: break;  // the actuator works; the joint does not move
  }
  return tau_cmd_[i];
}

void Plant::actuator_torque(double t, Vec& tau_act) const {
  tau_act.resize(n_);
  for (int i = 0; i < n_; ++i) tau_act[i] = actuator_torque(t, i);
}

double Plant::brake_torque(int i, double dq_i) const {
  return brake_cmd_[i] && !held_[i]
             ? -std::clamp(p_.brake.damping * dq_i, -p_.brake.max_torque[i], p_.brake.max_torque[i])
             : 0.0;
}

void Plant::derivative(double t, const Vec& q, const Vec& dq, Deriv& out) const {
  Mat M;
  Vec N, tau_act, rhs;
  robot_->mass_matrix(q, M);
  robot_->nonlinear_effects(q, dq, N);
  actuator_torque(t, tau_act);
  for (int i = 0; i < n_; ++i) out.brake[i] = brake_torque(i, dq[i]);
  rhs = tau_act + out.brake - N;
  solve_constrained(M, rhs, held_, out.ddq);
  out.dq = dq;
  out.zeta = tau_cmd_ - tau_act;
  Vec consumed;
  consumed.noalias() = M * out.ddq;
  consumed += N;
  for (int i = 0; i < n_; ++i) {
    if (!held_[i]) continue;
    // Eq. (5): a locked joint's fault is whatever the lock takes; a brake's hold is the brake's.
    if (locked_[i]) {
      out.zeta[i] = tau_cmd_[i] - consumed[i];
    } else {
      out.brake[i] = consumed[i] - tau_act[i];
    }
  }
}

void Plant::derivative2(double t, const Eigen::Vector2d& dq, const Eigen::Matrix2d& M,
                        const Eigen::Vector2d& N, Deriv2& out) const {
  Eigen::Vector2d tau_act;
  for (int i = 0; i < 2; ++i) {
    tau_act[i] = actuator_torque(t, i);
    out.brake[i] = brake_torque(i, dq[i]);
  }
  out.ddq = solve_constrained2(M, tau_act + out.brake - N, held_);
  out.dq = dq;
  out.zeta[0] = tau_cmd_[0] - tau_act[0];
  out.zeta[1] = tau_cmd_[1] - tau_act[1];
  if (!held_[0] && !held_[1]) return;
  const Eigen::Vector2d consumed = M * out.ddq + N;
  for (int i = 0; i < 2; ++i) {
    if (!held_[i]) continue;
    // Eq. (5), as in derivative().
    if (locked_[i]) {
      out.zeta[i] = tau_cmd_[i] - consumed[i];
    } else {
      out.brake[i] = consumed[i] - tau_act[i];
    }
  }
}

Plant::Dynamics2 Plant::dynamics2(const Eigen::Vector2d& q, const Eigen::Vector2d& dq) {
  if (cache_valid_ && q == cache_.q && dq == cache_.dq) return cache_;
  Dynamics2 d;
  d.q = q;
  d.dq = dq;
  d.c2 = std::cos(q[1]);
  d.s2 = std::sin(q[1]);
  wam_->dynamics2_trig(d.c2, d.s2, dq, d.M, d.N);
  return d;
}

// Stops joint i dead. The impulse acts on joint i alone, so (with the held joints fixed) the
// velocity change is dq' = -dq_i * Minv e_i / Minv_ii.
void Plant::hold_joint(int i) {
  if (held_[i]) return;
  Mat M;
  robot_->mass_matrix(q_, M);
  Vec e = Vec::Zero(n_), col;
  e[i] = 1.0;
  solve_constrained(M, e, held_, col);
  dq_ -= dq_[i] / col[i] * col;
  dq_[i] = 0.0;
  held_[i] = true;
}

const FaultSpec& Plant::inject(FaultSpec f) {
  if (f.joint < 0 || f.joint >= n_) {
    throw std::invalid_argument("joint " + std::to_string(f.joint + 1) + " is out of range 1.." +
                                std::to_string(n_));
  }
  if (!std::isfinite(f.onset_s) || !std::isfinite(f.slope) || !std::isfinite(f.tau_max)) {
    throw std::invalid_argument("a non-finite onset, slope or tau_max");
  }
  if (std::abs(f.onset_s) > 1e9) throw std::invalid_argument("an onset beyond 1e9 s");
  if (f.type == FaultType::kSaturated && f.tau_max < 0) {
    throw std::invalid_argument("a negative tau_max");
  }
  if (p_.faults.size() >= kMaxFaults) {
    throw std::invalid_argument("the plant already has " + std::to_string(kMaxFaults) + " faults");
  }
  int64_t onset = std::llround(f.onset_s / p_.dt);
  if (onset < k_) {  // passed: from the next step simulated
    onset = k_;
    f.onset_s = static_cast<double>(onset) * p_.dt;
  }
  p_.faults.push_back(f);
  onset_step_.push_back(onset);
  return p_.faults.back();
}

void Plant::update_holds(bool after_substep) {
  // Active faults for this step: the latest fault whose onset step has come, per joint.
  if (!after_substep) {
    joint_fault_.fill(nullptr);
    fault_active_.fill(false);
    std::array<int64_t, kMaxJoints> latest{};
    for (size_t f = 0; f < p_.faults.size(); ++f) {
      if (k_ < onset_step_[f]) continue;
      const int j = p_.faults[f].joint;
      if (joint_fault_[j] == nullptr || onset_step_[f] >= latest[j]) {
        joint_fault_[j] = &p_.faults[f];
        latest[j] = onset_step_[f];
      }
      fault_active_[j] = true;
    }
    for (int i = 0; i < n_; ++i) {
      const bool lock = joint_fault_[i] != nullptr && joint_fault_[i]->type == FaultType::kLocked;
      if (lock && !locked_[i]) {
        locked_[i] = true;
        hold_joint(i);
      }
      if (!lock) locked_[i] = false;
      if (held_[i] && !locked_[i] && !brake_cmd_[i]) held_[i] = false;  // brake released
    }
  }
  for (int i = 0; i < n_; ++i) {
    if (brake_cmd_[i] && !held_[i] && std::abs(dq_[i]) < p_.brake.hold_speed) hold_joint(i);
  }
}

void Plant::step(const TorqueCommand& cmd) {
  tau_cmd_ = cmd.tau;
  for (int i = 0; i < n_; ++i) {
    brake_cmd_[i] = cmd.brake[i];
    power_off_[i] = cmd.power_off[i];
  }
  update_holds(false);

  // The step-averaged fault and brake torques: each sub-step's weighted by its share of dt.
  truth_.zeta.setZero();
  truth_.brake_torque.setZero();
  if (fast2_) {
    integrate2(truth_.zeta, truth_.brake_torque);
  } else {
    integrate(truth_.zeta, truth_.brake_torque);
  }
  ++k_;
  sample_.tau_applied = tau_cmd_;
  for (int i = 0; i < n_; ++i) sample_.braked[i] = brake_cmd_[i];
  measure(/*first=*/false);
  compute_truth_state();
}

namespace {

// An explicit Runge-Kutta method: nodes c, the strictly lower matrix a, weights b. `fsal`: the
// last stage is evaluated at the sub-step's end state (its row of a is b), so it is the next
// sub-step's first. `embedded`: the weights of a lower-order solution, whose difference from b's
// estimates the local error.
struct Tableau {
  int stages;
  double c[7];
  double a[7][7];
  double b[7];
  bool fsal;
  bool adaptive;
  double embedded[7];
};

// Classical RK4, fixed sub-steps (h lambda <= 2.785 on the negative real axis).
constexpr Tableau kRk4{4,
                       {0, 0.5, 0.5, 1},
                       {{}, {0.5}, {0, 0.5}, {0, 0, 1}},
                       {1.0 / 6, 1.0 / 3, 1.0 / 3, 1.0 / 6},
                       false,
                       false,
                       {}};

// Dormand-Prince 5(4): the fifth-order solution, its error estimated by the embedded fourth-order
// one (h lambda <= 3.307 on the negative real axis).
constexpr Tableau kDp5{
    7,
    {0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1, 1},
    {{},
     {1.0 / 5},
     {3.0 / 40, 9.0 / 40},
     {44.0 / 45, -56.0 / 15, 32.0 / 9},
     {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
     {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
     {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84}},
    {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84, 0},
    true,
    true,
    {5179.0 / 57600, 0, 7571.0 / 16695, 393.0 / 640, -92097.0 / 339200, 187.0 / 2100, 1.0 / 40}};

const Tableau& tableau(PlantIntegrator m) { return m == PlantIntegrator::kRk4 ? kRk4 : kDp5; }

// A sub-step whose estimated error is below this fraction of the tolerance lets the next one be
// twice as long: the fourth-order estimate grows 2^5 = 32 times with the step, so this keeps a
// margin of 2.
constexpr double kCoarsen = 1.0 / 64;

}  // namespace

// The sub-step schedule, the same for both paths. A fixed method takes `substeps` equal
// sub-steps. The adaptive one takes sub-steps of dt / 2^level_: a sub-step whose error estimate
// exceeds the tolerance is taken again at half the length (down to dt / substeps, the finest,
// which is accepted whatever its estimate), and one well within it lets the next be twice as
// long where the two halves would tile the step. The level carries over from step to step.
// `trial(h)` evaluates a sub-step from the current state and returns its error over the
// tolerance; `accept(h)` commits it.
template <class Trial, class Accept>
void Plant::run_substeps(Trial&& trial, Accept&& accept) {
  if (!tableau(p_.integrator).adaptive) {
    const double h = p_.dt / p_.substeps;
    for (int s = 0; s < p_.substeps; ++s) {
      trial(h);
      accept(h);
    }
    stats_.substeps += p_.substeps;
    return;
  }
  const int finest = p_.substeps;
  int pos = 0;  // in sub-steps of the finest
  while (pos < finest) {
    const int n = 1 << level_;
    const double h = p_.dt / n;
    const double err = trial(h);
    if (err > 1.0 && n < finest) {
      ++level_;
      ++stats_.rejected;
      continue;
    }
    accept(h);
    ++stats_.substeps;
    pos += finest / n;
    if (err < kCoarsen && level_ > 0 && pos % (2 * finest / n) == 0) --level_;
  }
}

void Plant::integrate(Vec& zeta_sum, Vec& brake_sum) {
  const Tableau& tb = tableau(p_.integrator);
  double t = k_ * p_.dt;
  Vec qs(n_), dqs(n_);
  auto trial = [&](double h) {
    for (int i = 0; i < tb.stages; ++i) {
      qs = q_;
      dqs = dq_;
      for (int j = 0; j < i; ++j) {
        if (tb.a[i][j] == 0) continue;
        qs += (h * tb.a[i][j]) * k_general_[j].dq;
        dqs += (h * tb.a[i][j]) * k_general_[j].ddq;
      }
      derivative(t + tb.c[i] * h, qs, dqs, k_general_[i]);
    }
    if (!tb.adaptive) return 0.0;
    double err = 0;
    for (int i = 0; i < n_; ++i) {
      double eq = 0, edq = 0;
      for (int j = 0; j < tb.stages; ++j) {
        const double d = h * (tb.b[j] - tb.embedded[j]);
        eq += d * k_general_[j].dq[i];
        edq += d * k_general_[j].ddq[i];
      }
      err = std::max({err, std::abs(eq), std::abs(edq) * p_.dt});
    }
    return err / p_.tolerance;
  };
  auto accept = [&](double h) {
    const double w = h / p_.dt;
    for (int j = 0; j < tb.stages; ++j) {
      if (tb.b[j] == 0) continue;
      q_ += (h * tb.b[j]) * k_general_[j].dq;
      dq_ += (h * tb.b[j]) * k_general_[j].ddq;
      zeta_sum += (w * tb.b[j]) * k_general_[j].zeta;
      brake_sum += (w * tb.b[j]) * k_general_[j].brake;
    }
    for (int i = 0; i < n_; ++i) {
      if (held_[i]) dq_[i] = 0.0;  // exact, not merely to integration accuracy
    }
    t += h;
    update_holds(true);
  };
  run_substeps(trial, accept);
}

namespace {

// cos and sin of q2 + d from those of q2 (the angle-addition formulas), with cos d and sin d from
// their Taylor series: for |d| <= 1/64 the first omitted terms are below 1e-21, so the result is
// as exact as sincos's, to rounding. A larger d (a joint faster than 15.6 rad/s over a 1 ms
// sub-step) takes sincos.
void trig_shifted(double q2, double c2, double s2, double d, double& c, double& s) {
  if (std::abs(d) > 1.0 / 64) {
    c = std::cos(q2 + d);
    s = std::sin(q2 + d);
    return;
  }
  const double d2 = d * d;
  const double sin_d = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
  const double cos_d = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)));
  c = c2 * cos_d - s2 * sin_d;
  s = s2 * cos_d + c2 * sin_d;
}

}  // namespace

// integrate() for two joints, on fixed-size vectors: the state leaves them only for
// update_holds(), which may stop a joint. A sub-step's first stage is M and N at its start: from
// compute_truth_state() at the step's first, from the sub-step before's last stage where the
// method has it (FSAL) and no hold changed the state. Its later stages carry cos q2, sin q2 from
// there (trig_shifted), so sincos runs once per step, not at every stage.
void Plant::integrate2(Vec& zeta_sum, Vec& brake_sum) {
  using V2 = Eigen::Vector2d;
  const Tableau& tb = tableau(p_.integrator);
  const int last = tb.stages - 1;
  double t = k_ * p_.dt;
  V2 q(q_[0], q_[1]), dq(dq_[0], dq_[1]), zs = V2::Zero(), bs = V2::Zero();
  std::array<Deriv2, 7> k;
  Dynamics2 base, end, scratch;
  bool first_valid = false;  // base and k[0] are the state's now
  V2 dq_step, ddq_step;      // the sub-step's increments of q and dq
  auto trial = [&](double h) {
    if (!first_valid) {
      base = dynamics2(q, dq);
      derivative2(t, dq, base.M, base.N, k[0]);
      first_valid = true;
    }
    for (int i = 1; i < tb.stages; ++i) {
      V2 dq_inc = V2::Zero(), ddq_inc = V2::Zero();
      for (int j = 0; j < i; ++j) {
        if (tb.a[i][j] == 0) continue;
        dq_inc += (h * tb.a[i][j]) * k[j].dq;
        ddq_inc += (h * tb.a[i][j]) * k[j].ddq;
      }
      const bool at_end = tb.fsal && i == last;  // its row of a is b: the sub-step's increments
      if (at_end) dq_step = dq_inc, ddq_step = ddq_inc;
      Dynamics2& st = at_end ? end : scratch;
      trig_shifted(base.q[1], base.c2, base.s2, dq_inc[1], st.c2, st.s2);
      st.dq = dq + ddq_inc;
      wam_->dynamics2_trig(st.c2, st.s2, st.dq, st.M, st.N);
      derivative2(t + tb.c[i] * h, st.dq, st.M, st.N, k[i]);
    }
    if (!tb.fsal) {
      dq_step = ddq_step = V2::Zero();
      for (int j = 0; j < tb.stages; ++j) {
        dq_step += (h * tb.b[j]) * k[j].dq;
        ddq_step += (h * tb.b[j]) * k[j].ddq;
      }
    }
    if (!tb.adaptive) return 0.0;
    V2 eq = V2::Zero(), edq = V2::Zero();
    for (int j = 0; j < tb.stages; ++j) {
      const double d = h * (tb.b[j] - tb.embedded[j]);
      eq += d * k[j].dq;
      edq += d * k[j].ddq;
    }
    return std::max(eq.cwiseAbs().maxCoeff(), edq.cwiseAbs().maxCoeff() * p_.dt) / p_.tolerance;
  };
  auto accept = [&](double h) {
    q += dq_step;
    dq += ddq_step;
    const double w = h / p_.dt;
    for (int j = 0; j < tb.stages; ++j) {
      if (tb.b[j] == 0) continue;
      zs += (w * tb.b[j]) * k[j].zeta;
      bs += (w * tb.b[j]) * k[j].brake;
    }
    for (int i = 0; i < 2; ++i) {
      if (held_[i]) dq[i] = 0.0;  // exact, not merely to integration accuracy
    }
    t += h;
    q_[0] = q[0], q_[1] = q[1], dq_[0] = dq[0], dq_[1] = dq[1];
    const JointMask held_before = held_;
    update_holds(true);
    const V2 dq_after(dq_[0], dq_[1]);
    first_valid = tb.fsal && held_ == held_before && dq_after == dq;
    if (first_valid) {
      base = end;
      base.q = q;
      k[0] = k[last];
    }
    dq = dq_after;
  };
  run_substeps(trial, accept);
  zeta_sum[0] = zs[0], zeta_sum[1] = zs[1];
  brake_sum[0] = bs[0], brake_sum[1] = bs[1];
}

void Plant::measure(bool first) {
  sample_.k = k_;
  sample_.t = k_ * p_.dt;
  if (p_.sensors.ideal) {
    sample_.q = q_;
    sample_.dq = dq_;
    return;
  }
  sample_.q.resize(n_);
  sample_.dq.resize(n_);
  for (int i = 0; i < n_; ++i) {
    double qm = q_[i];
    if (p_.sensors.noise_std[i] > 0) qm += p_.sensors.noise_std[i] * normal_(rng_);
    const double qu = p_.sensors.quantum[i];
    if (qu > 0) qm = qu * std::round(qm / qu);
    sample_.q[i] = qm;
    if (first) {
      sample_.dq[i] = dq_[i];  // the filter starts in steady state
      continue;
    }
    // Filtered backward difference.
    const double x = (qm - q_meas_prev_[i]) / p_.dt;
    const double y = b0_ * x + b1_ * vx1_[i] + b2_ * vx2_[i] - a1_ * vy1_[i] - a2_ * vy2_[i];
    vx2_[i] = vx1_[i];
    vx1_[i] = x;
    vy2_[i] = vy1_[i];
    vy1_[i] = y;
    sample_.dq[i] = y;
  }
  q_meas_prev_ = sample_.q;
}

void Plant::compute_truth_state() {
  truth_.k = k_;
  truth_.t = k_ * p_.dt;
  truth_.q = q_;
  truth_.dq = dq_;
  if (fast2_) {
    Deriv2 d;
    cache_valid_ = false;
    cache_ = dynamics2(Eigen::Vector2d(q_[0], q_[1]), Eigen::Vector2d(dq_[0], dq_[1]));
    cache_valid_ = true;  // the next step's first evaluation, unless a hold changes the state
    derivative2(truth_.t, cache_.dq, cache_.M, cache_.N, d);
    truth_.ddq = d.ddq;
    truth_.zeta_bar =
        solve_constrained2(cache_.M, Eigen::Vector2d(truth_.zeta[0], truth_.zeta[1]), {});
  } else {
    Deriv d = k_general_[0];
    derivative(truth_.t, q_, dq_, d);
    truth_.ddq = d.ddq;
    Mat M;
    robot_->mass_matrix(q_, M);
    truth_.zeta_bar = M.llt().solve(truth_.zeta);
  }
  truth_.fault_active = fault_active_;
  truth_.held = held_;
}

}  // namespace rfdi
