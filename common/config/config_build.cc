// ConfigBuilder::build(): validation of every field and translation into SystemParams.
#include <cmath>
#include <sstream>

#include "common/config/config.h"
#include "common/plant/plant.h"

namespace rfdi {
namespace {

using config::Config;

class Checker {
 public:
  Checker(const ConfigBuilder& b, int n) : b_(b), n_(n) {}

  void fail(const std::string& path, const std::string& what) {
    const std::string where = b_.origin(path);
    errors_ << (where.empty() ? "" : where + ": ") << path << ": " << what << "\n";
    ++count_;
  }
  template <typename T>
  static std::string str(T v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }
  // A scalar within [lo, hi] (open at the ends when the flags say so).
  void range(const std::string& path, double v, double lo, double hi, bool lo_open = false) {
    if (!std::isfinite(v)) return fail(path, "expected a finite number, got " + str(v));
    if (v < lo || (lo_open && v == lo) || v > hi) {
      fail(path, "expected a value in " + std::string(lo_open ? "(" : "[") + str(lo) + ", " +
                     str(hi) + "], got " + str(v));
    }
  }
  void positive(const std::string& path, double v) { range(path, v, 0, INFINITY, true); }
  void nonneg(const std::string& path, double v) { range(path, v, 0, INFINITY); }
  // A per-joint list: exactly n values, each checked by `each`.
  template <typename L, typename F>
  void per_joint(const std::string& path, const L& list, F each) {
    if (list.size() != n_) {
      return fail(path, "expected " + str(n_) + " values (one per joint), got " +
                            str(list.size()));
    }
    for (int i = 0; i < list.size(); ++i) each(path, list.Get(i));
  }
  void joints_positive(const std::string& path, const google::protobuf::RepeatedField<double>& l) {
    per_joint(path, l, [&](const std::string& p, double v) { positive(p, v); });
  }
  void joints_nonneg(const std::string& path, const google::protobuf::RepeatedField<double>& l) {
    per_joint(path, l, [&](const std::string& p, double v) { nonneg(p, v); });
  }
  void joints_finite(const std::string& path, const google::protobuf::RepeatedField<double>& l) {
    per_joint(path, l,
              [&](const std::string& p, double v) { range(p, v, -INFINITY, INFINITY); });
  }
  void require(bool ok, const std::string& path, const std::string& what) {
    if (!ok) fail(path, what);
  }
  void done() const {
    if (count_ > 0) throw ConfigError("invalid configuration:\n" + errors_.str());
  }

 private:
  const ConfigBuilder& b_;
  int n_;
  std::ostringstream errors_;
  int count_ = 0;
};

Vec to_vec(const google::protobuf::RepeatedField<double>& l) {
  Vec v(l.size());
  for (int i = 0; i < l.size(); ++i) v[i] = l.Get(i);
  return v;
}

FaultType to_fault_type(config::FaultType t) {
  switch (t) {
    case config::LOCKED: return FaultType::kLocked;
    case config::RAMP: return FaultType::kRamp;
    case config::SATURATED: return FaultType::kSaturated;
    default: return FaultType::kFreeSwinging;
  }
}

}  // namespace

SystemParams ConfigBuilder::build() const {
  const Config c = config();
  const int n = 2;  // the only built-in robot is the two-link WAM
  Checker k(*this, n);

  const auto& run = c.run();
  k.require(!run.scenario().empty(), "run.scenario", "expected a scenario name");
  k.range("run.duration_s", run.duration_s(), 0, 1e6, true);
  k.range("run.dt_s", run.dt_s(), 0, 0.1, true);

  const auto& rb = c.robot();
  k.require(rb.model() == "wam2", "robot.model",
            "unknown robot model '" + rb.model() + "' (expected: wam2)");
  k.positive("robot.p1", rb.p1());
  k.positive("robot.p2", rb.p2());
  k.positive("robot.p3", rb.p3());
  if (rb.p3() * (rb.p1() - rb.p3()) <= rb.p2() * rb.p2()) {
    k.fail("robot.p1", "M(q) is not positive definite: need p3 (p1 - p3) > p2^2");
  }
  k.joints_nonneg("robot.fd", rb.fd());
  k.joints_nonneg("robot.fs", rb.fs());
  k.nonneg("robot.coulomb_smoothing", rb.coulomb_smoothing());

  const auto& pl = c.plant();
  k.range("plant.substeps", pl.substeps(), 1, 1000);
  k.positive("plant.coulomb_smoothing", pl.coulomb_smoothing());
  const auto& mm = pl.mismatch();
  for (auto [name, v] : {std::pair{"p1", mm.p1()}, {"p2", mm.p2()}, {"p3", mm.p3()},
                         {"fd1", mm.fd1()}, {"fd2", mm.fd2()}, {"fs1", mm.fs1()},
                         {"fs2", mm.fs2()}}) {
    k.range(std::string("plant.mismatch.") + name, v, 0, 100, true);
  }
  k.joints_nonneg("plant.brake.max_torque", pl.brake().max_torque());
  k.positive("plant.brake.damping", pl.brake().damping());
  k.positive("plant.brake.hold_speed", pl.brake().hold_speed());
  k.joints_finite("plant.q0", pl.q0());
  k.joints_finite("plant.dq0", pl.dq0());
  const auto& se = pl.sensors();
  k.positive("plant.sensors.encoder_counts", se.encoder_counts());
  k.joints_positive("plant.sensors.gear_ratio", se.gear_ratio());
  k.nonneg("plant.sensors.noise_counts", se.noise_counts());
  k.nonneg("plant.sensors.noise_scale", se.noise_scale());
  k.range("plant.sensors.velocity_cutoff_hz", se.velocity_cutoff_hz(), 0,
          0.45 / std::max(run.dt_s(), 1e-9), true);

  const auto& fdef = c.fault_defaults();
  k.joints_finite("fault_defaults.ramp_slope", fdef.ramp_slope());
  k.joints_positive("fault_defaults.saturated_tau_max", fdef.saturated_tau_max());
  k.joints_nonneg("fault_defaults.onset_s", fdef.onset_s());
  k.require(static_cast<size_t>(c.faults_size()) <= Plant::kMaxFaults, "faults",
            "at most " + std::to_string(Plant::kMaxFaults) + " faults, got " +
                std::to_string(c.faults_size()));
  for (int i = 0; i < c.faults_size(); ++i) {
    const auto& f = c.faults(i);
    const std::string p = "faults[" + std::to_string(i) + "]";
    k.require(f.has_joint() && f.joint() >= 1 && f.joint() <= n, p + ".joint",
              "expected a joint in 1.." + std::to_string(n) +
                  (f.has_joint() ? ", got " + std::to_string(f.joint()) : ", got none"));
    k.require(f.type() != config::FAULT_TYPE_UNSPECIFIED, p + ".type",
              "expected FREE_SWINGING, LOCKED, RAMP or SATURATED");
    if (f.has_onset_s()) k.range(p + ".onset_s", f.onset_s(), 0, run.duration_s());
    if (f.has_slope()) k.range(p + ".slope", f.slope(), -INFINITY, INFINITY);
    if (f.has_tau_max()) k.positive(p + ".tau_max", f.tau_max());
  }

  const auto& co = c.controller();
  k.joints_nonneg("controller.kp", co.kp());
  k.joints_nonneg("controller.kd", co.kd());
  k.joints_positive("controller.torque_limit", co.torque_limit());
  k.nonneg("controller.amplitude", co.amplitude());
  k.nonneg("controller.frequency", co.frequency());
  k.positive("controller.stop_time_s", co.stop_time_s());
  k.positive("controller.time_scale_rate", co.time_scale_rate());

  const auto& de = c.detector();
  k.positive("detector.alpha", de.alpha());
  k.positive("detector.beta", de.beta());
  k.joints_positive("detector.mu", de.mu());
  k.range("detector.persistence", de.persistence(), 1, 1e6);
  k.range("detector.isolation_window_s", de.isolation_window_s(), 0, 10);
  k.range("detector.isolation_persistence_s", de.isolation_persistence_s(), 0, 1);

  const auto& id = c.identifier();
  k.require(id.method() != config::METHOD_UNSPECIFIED, "identifier.method",
            "expected SEED_OBSERVER or MOMENTUM_OBSERVER");
  k.require(id.start() != config::START_UNSPECIFIED, "identifier.start",
            "expected AT_DETECTION or ALWAYS");
  k.joints_nonneg("identifier.k0", id.k0());
  k.joints_nonneg("identifier.k1", id.k1());
  k.joints_positive("identifier.momentum_gain", id.momentum_gain());

  const auto& su = c.supervisor();
  k.range("supervisor.latency_steps", su.latency_steps(), 0, 1e6);
  k.range("supervisor.classify_period_steps", su.classify_period_steps(), 1, 1e6);
  k.range("supervisor.min_time_scale", su.min_time_scale(), 0, 1, true);
  const auto& cl = su.classifier();
  k.nonneg("supervisor.classifier.settle_s", cl.settle_s());
  k.positive("supervisor.classifier.min_window_s", cl.min_window_s());
  k.range("supervisor.classifier.max_window_s", cl.max_window_s(), cl.min_window_s(), 3600);
  k.range("supervisor.classifier.decimation", cl.decimation(), 1, 1e4);
  k.positive("supervisor.classifier.abs_tolerance", cl.abs_tolerance());
  k.nonneg("supervisor.classifier.rel_tolerance", cl.rel_tolerance());
  k.positive("supervisor.classifier.ramp_min_t_stat", cl.ramp_min_t_stat());
  k.range("supervisor.classifier.saturation_min_fraction", cl.saturation_min_fraction(), 0, 1);
  k.positive("supervisor.classifier.locked_max_speed", cl.locked_max_speed());
  k.nonneg("supervisor.classifier.locked_min_tau_std", cl.locked_min_tau_std());
  k.nonneg("supervisor.classifier.locked_travel_counts", cl.locked_travel_counts());
  k.nonneg("supervisor.classifier.noise_floor_fs_fraction", cl.noise_floor_fs_fraction());
  k.positive("supervisor.classifier.locked_min_window_s", cl.locked_min_window_s());
  k.nonneg("supervisor.classifier.locked_onset_speed", cl.locked_onset_speed());
  k.positive("supervisor.classifier.ramp_min_slope", cl.ramp_min_slope());
  k.positive("supervisor.classifier.ramp_exclusion_z", cl.ramp_exclusion_z());
  k.positive("supervisor.classifier.ramp_max_slope", cl.ramp_max_slope());
  k.nonneg("supervisor.classifier.ramp_max_onset_lead_s", cl.ramp_max_onset_lead_s());
  k.range("supervisor.commit_probability", su.commit_probability(), 0.5, 1);
  k.range("supervisor.commit_after", su.commit_after(), 1, 1000);
  k.range("supervisor.revise_probability", su.revise_probability(), 0.5, 1);
  k.range("supervisor.revise_after", su.revise_after(), 1, 1000);
  k.range("supervisor.candidate_min_probability", su.candidate_min_probability(), 0, 0.5);
  k.nonneg("supervisor.release_after_s", su.release_after_s());
  k.positive("supervisor.rest_speed", su.rest_speed());
  k.positive("supervisor.watch_travel_counts", su.watch_travel_counts());
  k.nonneg("supervisor.classifier.bic_penalty", cl.bic_penalty());
  for (int i = 0; i < su.responses_size(); ++i) {
    const auto& r = su.responses(i);
    const std::string p = "supervisor.responses[" + std::to_string(i) + "]";
    k.require(r.fault_class() != config::CLASS_UNSPECIFIED, p + ".fault_class", "expected a class");
    k.require(r.action() != config::ACTION_UNSPECIFIED, p + ".action", "expected an action");
    k.require(r.severity() != config::SEVERITY_UNSPECIFIED, p + ".severity",
              "expected INFO, WARNING or CRITICAL");
  }
  k.range("dds.domain", c.dds().domain(), 0, 232);
  k.require(run.mode() == "lockstep" || run.mode() == "realtime", "run.mode",
            "unknown mode '" + run.mode() + "' (expected: lockstep, realtime)");
  k.range("plant.command_miss_limit", c.plant().command_miss_limit(), 1, 1e6);
  k.range("dds.heartbeat_period_ms", c.dds().heartbeat_period_ms(), 0, 1e4, true);
  k.range("dds.service_timeout_ms", c.dds().service_timeout_ms(), c.dds().heartbeat_period_ms(),
          1e5, true);
  k.done();

  SystemParams s;
  s.scenario = run.scenario();
  s.duration_s = run.duration_s();
  s.dt = run.dt_s();
  s.seed = run.seed();
  s.steps = std::llround(s.duration_s / s.dt);

  s.model.p1 = rb.p1();
  s.model.p2 = rb.p2();
  s.model.p3 = rb.p3();
  for (int i = 0; i < n; ++i) {
    s.model.fd[i] = rb.fd(i);
    s.model.fs[i] = rb.fs(i);
  }
  s.plant_ideal = pl.ideal();
  s.truth = s.model;
  if (!s.plant_ideal) {
    s.truth.p1 *= mm.p1();
    s.truth.p2 *= mm.p2();
    s.truth.p3 *= mm.p3();
    s.truth.fd[0] *= mm.fd1();
    s.truth.fd[1] *= mm.fd2();
    s.truth.fs[0] *= mm.fs1();
    s.truth.fs[1] *= mm.fs2();
  }
  s.coulomb_smoothing = pl.coulomb_smoothing();
  s.model_coulomb_smoothing = rb.coulomb_smoothing();

  PlantParams& pp = s.plant;
  pp.dt = s.dt;
  pp.substeps = pl.substeps();
  pp.q0 = to_vec(pl.q0());
  pp.dq0 = to_vec(pl.dq0());
  pp.brake.max_torque = to_vec(pl.brake().max_torque());
  pp.brake.damping = pl.brake().damping();
  pp.brake.hold_speed = pl.brake().hold_speed();
  pp.sensors.ideal = se.ideal();
  pp.sensors.quantum = Vec(n);
  pp.sensors.noise_std = Vec(n);
  for (int i = 0; i < n; ++i) {
    const double count = 2.0 * M_PI / (se.encoder_counts() * se.gear_ratio(i));
    pp.sensors.quantum[i] = se.noise_scale() * count;
    pp.sensors.noise_std[i] = se.noise_scale() * se.noise_counts() * count;
  }
  pp.sensors.velocity_cutoff_hz = se.velocity_cutoff_hz();
  pp.seed = s.seed;
  for (const auto& f : c.faults()) {
    FaultSpec spec;
    spec.joint = f.joint() - 1;
    spec.type = to_fault_type(f.type());
    spec.onset_s = f.has_onset_s() ? f.onset_s() : fdef.onset_s(spec.joint);
    spec.slope = f.has_slope() ? f.slope() : fdef.ramp_slope(spec.joint);
    spec.tau_max = f.has_tau_max() ? f.tau_max() : fdef.saturated_tau_max(spec.joint);
    pp.faults.push_back(spec);
  }

  ControllerParams& cp = s.controller;
  cp.dt = s.dt;
  cp.kp = to_vec(co.kp());
  cp.kd = to_vec(co.kd());
  cp.torque_limit = to_vec(co.torque_limit());
  cp.amplitude = co.amplitude();
  cp.frequency = co.frequency();
  cp.stop_time_s = co.stop_time_s();
  cp.time_scale_rate = co.time_scale_rate();

  s.detector.dt = s.dt;
  s.detector.alpha = de.alpha();
  s.detector.beta = de.beta();
  s.detector.mu = to_vec(de.mu());
  s.detector.persistence = de.persistence();
  s.detector.isolation_window_steps = static_cast<int>(std::llround(de.isolation_window_s() / s.dt));
  s.detector.isolation_persistence =
      std::max(1, static_cast<int>(std::llround(de.isolation_persistence_s() / s.dt)));

  s.identifier.dt = s.dt;
  s.identifier.method = id.method() == config::MOMENTUM_OBSERVER
                            ? IdentifierMethod::kMomentumObserver
                            : IdentifierMethod::kSeedObserver;
  s.identifier.k0 = to_vec(id.k0());
  s.identifier.k1 = to_vec(id.k1());
  s.identifier.momentum_gain = to_vec(id.momentum_gain());
  s.identifier_always_on = id.start() == config::ALWAYS;

  SupervisorParams& sp = s.supervisor;
  sp.dt = s.dt;
  sp.apply_responses = su.apply_responses();
  sp.latency_steps = su.latency_steps();
  sp.classify_period_steps = su.classify_period_steps();
  sp.min_time_scale = su.min_time_scale();
  sp.amplitude = co.amplitude();
  sp.frequency = co.frequency();
  ClassifierParams& cf = sp.classifier;
  cf.dt = s.dt;
  cf.settle_s = cl.settle_s();
  cf.min_window_s = cl.min_window_s();
  cf.max_window_s = cl.max_window_s();
  cf.decimation = cl.decimation();
  cf.abs_tolerance = cl.abs_tolerance();
  cf.rel_tolerance = cl.rel_tolerance();
  cf.ramp_min_t_stat = cl.ramp_min_t_stat();
  cf.saturation_min_fraction = cl.saturation_min_fraction();
  cf.locked_max_speed = cl.locked_max_speed();
  cf.locked_min_tau_std = cl.locked_min_tau_std();
  cf.locked_min_window_s = cl.locked_min_window_s();

  cf.ramp_min_slope = cl.ramp_min_slope();
  cf.ramp_exclusion_z = cl.ramp_exclusion_z();
  cf.ramp_max_slope = cl.ramp_max_slope();
  cf.ramp_max_onset_lead_s = cl.ramp_max_onset_lead_s();
  // Travel limits from the sensors: whole counts plus the span the encoder noise covers over
  // the longest window, 2 sqrt(2 ln N) sigma for N samples.
  {
    const double samples = std::max(2.0, cl.max_window_s() / (s.dt * cl.decimation()));
    const double span = 2.0 * std::sqrt(2.0 * std::log(samples));
    const auto& sen = s.plant.sensors;
    for (int i = 0; i < static_cast<int>(sen.quantum.size()) && i < 2; ++i) {
      const double q = sen.ideal ? 0.0 : sen.quantum[i];
      const double noise = sen.ideal ? 0.0 : span * sen.noise_std[i];
      cf.locked_max_travel[i] = cl.locked_travel_counts() * q + noise + 1e-6;
      // M11 = p1 + 2 p2 cos q2 >= p1 - 2 p2, M22 = p3 (eq. 26).
      const double m_min = i == 0 ? s.model.p1 - 2 * s.model.p2 : s.model.p3;
      cf.locked_onset_speed[i] =
          std::max(cl.locked_onset_speed(),
                   std::sqrt(16 * cf.locked_max_travel[i] * s.model.fs[i] / std::max(m_min, 1e-6)));
      // A still joint's velocity estimate dithers by more than the friction's smoothing speed,
      // so its estimated torque swings by a part of f_s: the tolerance floor.
      if (!sen.ideal) cf.noise_floor[i] = cl.noise_floor_fs_fraction() * s.model.fs[i];
      sp.watch_travel[i] = su.watch_travel_counts() * q + noise + 1e-5;
    }
  }
  sp.commit_probability = su.commit_probability();
  sp.commit_after = su.commit_after();
  sp.revise_probability = su.revise_probability();
  sp.revise_after = su.revise_after();
  sp.candidate_min_probability = su.candidate_min_probability();
  sp.release_watch = su.release_watch();
  sp.release_after_s = su.release_after_s();
  sp.rest_speed = su.rest_speed();
  sp.stop_time_s = co.stop_time_s();
  sp.coulomb_smoothing = s.model_coulomb_smoothing;
  sp.ramp_min_slope = cl.ramp_min_slope();
  cf.bic_penalty = cl.bic_penalty();
  for (auto& r : sp.rules) r = ResponseRule{Action::kControlledStop, Severity::kCritical};
  for (const auto& r : su.responses()) {
    ResponseRule rule;
    rule.action = static_cast<Action>(r.action() == config::NONE ? 0 : static_cast<int>(r.action()));
    rule.severity = static_cast<Severity>(static_cast<int>(r.severity()) - 1);
    sp.rules[static_cast<int>(r.fault_class())] = rule;
  }
  s.mode = run.mode();
  s.command_miss_limit = c.plant().command_miss_limit();
  s.dds_domain = c.dds().domain();
  s.dds_profile_file = c.dds().profile_file();
  s.heartbeat_period_s = c.dds().heartbeat_period_ms() * 1e-3;
  s.service_timeout_s = c.dds().service_timeout_ms() * 1e-3;
  return s;
}

}  // namespace rfdi
