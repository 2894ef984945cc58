// ConfigBuilder::build(): validation of every field and translation into SystemParams.
//
// Every field is checked against the bounds the schema declares with it (rfdi_config.proto,
// Bounds); what involves several fields is checked here, each with its reason: the run's steps,
// the RK4 sub-step against the stiffest friction and brake, the estimators' explicit Euler, the
// velocity filter against Nyquist, the classifier's window in samples and the memory it takes.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <utility>

#include "common/config/config.h"
#include "common/plant/plant.h"

namespace rfdi {
namespace pb = google::protobuf;
namespace {

using config::Config;

template <typename T>
std::string str(T v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

class Checker {
 public:
  Checker(const ConfigBuilder& b, int n) : b_(b), n_(n) {}

  void fail(const std::string& path, const std::string& what) {
    const std::string where = b_.origin(path);
    errors_ << (where.empty() ? "" : where + ": ") << path << ": " << what << "\n";
    ++count_;
  }
  void require(bool ok, const std::string& path, const std::string& what) {
    if (!ok) fail(path, what);
  }
  [[nodiscard]] bool ok() const { return count_ == 0; }
  void done() const {
    if (count_ > 0) throw ConfigError("invalid configuration:\n" + errors_.str());
  }

  // Every field of `m` (at `prefix`) against the bounds its schema declares. Inside a list
  // element (`in_list`: a fault, a response rule) a field left unset is left to the code that
  // reads it; everywhere else the defaults set every field.
  void fields(const pb::Message& m, const std::string& prefix, bool in_list) {
    const pb::Descriptor* d = m.GetDescriptor();
    const pb::Reflection* r = m.GetReflection();
    for (int i = 0; i < d->field_count(); ++i) {
      const pb::FieldDescriptor* f = d->field(i);
      const std::string path = prefix.empty() ? f->name() : prefix + "." + f->name();
      const config::Bounds& b = f->options().GetExtension(config::bounds);
      if (!f->is_repeated()) {
        if (in_list && !r->HasField(m, f)) continue;
        if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
          fields(r->GetMessage(m, f), path, in_list);
        } else {
          value(m, f, -1, path, b, "");
        }
        continue;
      }
      const int size = r->FieldSize(m, f);
      if (b.per_joint()) {
        if (size != n_) {
          fail(path, "expected " + str(n_) + " values (one per joint), got " + str(size));
          continue;
        }
      } else if (size > static_cast<int>(b.max_count())) {
        fail(path, "expected at most " + str(b.max_count()) + " entries" +
                       (b.why().empty() ? "" : " (" + b.why() + ")") + ", got " + str(size));
        continue;
      }
      for (int j = 0; j < size; ++j) {
        if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
          fields(r->GetRepeatedMessage(m, f, j), path + "[" + str(j) + "]", true);
        } else {
          value(m, f, j, path, b, size > 1 ? " (value " + str(j + 1) + " of " + str(size) + ")" : "");
        }
      }
    }
  }

  // A number against [lo, hi] (open at lo when the flag says so), as the schema's bounds would.
  void range(const std::string& path, double v, double lo, double hi, bool lo_open,
             const std::string& why, const std::string& which = "") {
    if (!std::isfinite(v)) return fail(path, "expected a finite number, got " + str(v) + which);
    if (v < lo || (lo_open && v == lo) || v > hi) {
      fail(path, "expected a value in " + std::string(lo_open ? "(" : "[") + str(lo) + ", " +
                     str(hi) + "]" + (why.empty() ? "" : " (" + why + ")") + ", got " + str(v) +
                     which);
    }
  }

 private:
  void value(const pb::Message& m, const pb::FieldDescriptor* f, int index,
             const std::string& path, const config::Bounds& b, const std::string& which) {
    const pb::Reflection* r = m.GetReflection();
    const bool rep = index >= 0;
    double x = 0;
    switch (f->cpp_type()) {
      case pb::FieldDescriptor::CPPTYPE_BOOL: return;
      case pb::FieldDescriptor::CPPTYPE_ENUM: {
        const int v = rep ? r->GetRepeatedEnumValue(m, f, index) : r->GetEnumValue(m, f);
        if (v != 0 && f->enum_type()->FindValueByNumber(v) != nullptr) return;
        std::string names;
        for (int i = 1; i < f->enum_type()->value_count(); ++i) {
          names += (i > 1 ? ", " : "") + f->enum_type()->value(i)->name();
        }
        return fail(path, "expected one of " + names + which);
      }
      case pb::FieldDescriptor::CPPTYPE_STRING: {
        const std::string s = rep ? r->GetRepeatedString(m, f, index) : r->GetString(m, f);
        const size_t max = b.has_max_length() ? b.max_length() : kMaxStringBytes;
        if (!valid_utf8(s)) return fail(path, "expected valid UTF-8 text" + which);
        if (s.find('\0') != std::string::npos) return fail(path, "expected text without NUL" + which);
        if (s.size() > max) {
          return fail(path, "expected at most " + str(max) + " bytes, got " + str(s.size()) + which);
        }
        return;
      }
      case pb::FieldDescriptor::CPPTYPE_DOUBLE:
        x = rep ? r->GetRepeatedDouble(m, f, index) : r->GetDouble(m, f);
        break;
      case pb::FieldDescriptor::CPPTYPE_FLOAT:
        x = rep ? r->GetRepeatedFloat(m, f, index) : r->GetFloat(m, f);
        break;
      case pb::FieldDescriptor::CPPTYPE_INT32:
        x = rep ? r->GetRepeatedInt32(m, f, index) : r->GetInt32(m, f);
        break;
      case pb::FieldDescriptor::CPPTYPE_INT64:
        x = static_cast<double>(rep ? r->GetRepeatedInt64(m, f, index) : r->GetInt64(m, f));
        break;
      case pb::FieldDescriptor::CPPTYPE_UINT32:
        x = rep ? r->GetRepeatedUInt32(m, f, index) : r->GetUInt32(m, f);
        break;
      case pb::FieldDescriptor::CPPTYPE_UINT64:
        x = static_cast<double>(rep ? r->GetRepeatedUInt64(m, f, index) : r->GetUInt64(m, f));
        break;
      default: return;
    }
    if (!b.has_min() || !b.has_max()) {
      return fail(path, "the schema declares no bounds for this field");
    }
    range(path, x, b.min(), b.max(), b.min_open(), b.why(), which);
  }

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

// The classifier's window in samples (Classifier's ring holds this plus one).
double window_samples(double max_window_s, double dt, int decimation) {
  return max_window_s / (dt * decimation);
}

// What the classifier allocates for a window of `samples`: per joint five doubles a sample
// (t, tau, act, dq, q), and its workspace (an int and a double a sample).
double classifier_bytes(int n, double samples) {
  return (samples + 1) * (n * 5.0 * sizeof(double) + sizeof(int) + sizeof(double));
}

// The memory a run may take: kMaxRunBytes, and no more than a quarter of the machine's.
double run_memory_limit() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  const double machine = pages > 0 && page > 0 ? static_cast<double>(pages) * page : kMaxRunBytes;
  return std::min(kMaxRunBytes, machine / 4);
}

// The largest eigenvalue over q2 of M(q)^-1 D for the two-link arm of eq. (26), D = diag(d): the
// fastest rate, 1/s, at which a velocity-proportional torque d q' (friction's slope, a brake's
// damping) brings a joint to rest. M(q) is sampled over cos q2 in [-1, 1] (M depends on q2 only).
double stiffest_rate(const Wam2Params& w, const std::array<double, 2>& d) {
  double worst = 0;
  for (int k = 0; k <= 64; ++k) {
    const double c = -1.0 + k / 32.0;
    const double m11 = w.p1 + 2 * w.p2 * c, m12 = w.p3 + w.p2 * c, m22 = w.p3;
    const double det = m11 * m22 - m12 * m12;
    // D^1/2 M^-1 D^1/2, symmetric: its largest eigenvalue.
    const double a = d[0] * m22 / det, b = -std::sqrt(d[0] * d[1]) * m12 / det,
                 e = d[1] * m11 / det;
    const double half = 0.5 * (a + e), disc = std::sqrt(0.25 * (a - e) * (a - e) + b * b);
    worst = std::max(worst, half + disc);
  }
  return worst;
}

// The stability intervals on the negative real axis: h lambda <= 2.785 for classical RK4, 3.307
// for Dormand-Prince 5; the margin (0.9 of each) keeps the finest sub-step clear of the edge,
// where the friction would ring.
constexpr double kRk4MaxStep = 2.5;
constexpr double kDp5MaxStep = 2.97;

void check_across_fields(Checker& k, const Config& c, int n) {
  const auto& run = c.run();
  const double dt = run.dt_s();
  const double steps = run.duration_s() / dt;
  if (std::llround(steps) < 1 || steps > kMaxSteps) {
    k.fail("run.duration_s", "expected 1 to " + str(kMaxSteps) +
                                 " steps of run.dt_s (" + str(dt) + " s), got " + str(steps));
  }
  k.require(!run.scenario().empty(), "run.scenario", "expected a scenario name");
  for (const unsigned char ch : run.scenario()) {
    if (ch < 0x20 || ch == 0x7f) {
      k.fail("run.scenario", "expected a printable name, got a control character");
      break;
    }
  }
  const auto& rb = c.robot();
  k.require(rb.model() == "wam2", "robot.model",
            "unknown robot model '" + printable(rb.model()) + "' (expected: wam2)");
  if (rb.p3() * (rb.p1() - rb.p3()) <= rb.p2() * rb.p2()) {
    k.fail("robot.p1", "M(q) is not positive definite: need p3 (p1 - p3) > p2^2");
    return;  // the checks below divide by det M
  }

  const auto& pl = c.plant();
  const auto& se = pl.sensors();
  k.range("plant.sensors.velocity_cutoff_hz", se.velocity_cutoff_hz(), 0, 0.45 / dt, true,
          "at most 0.45 / run.dt_s: below Nyquist, where the bilinear transform holds");
  // The finest sub-step against the stiffest velocity-proportional torque of the true plant: the
  // brake's damping, viscous friction and the slope f_s / v_s of the smooth Coulomb friction.
  const bool dp5 = pl.integrator() == config::DP5;
  if (dp5 && (pl.substeps() & (pl.substeps() - 1)) != 0) {
    k.fail("plant.substeps", "DP5 halves its sub-step: expected a power of two, got " +
                                 std::to_string(pl.substeps()));
  }
  {
    const auto& mm = pl.mismatch();
    Wam2Params truth{rb.p1(), rb.p2(), rb.p3(), {rb.fd(0), rb.fd(1)}, {rb.fs(0), rb.fs(1)}};
    if (!pl.ideal()) {
      truth = {rb.p1() * mm.p1(), rb.p2() * mm.p2(), rb.p3() * mm.p3(),
               {rb.fd(0) * mm.fd1(), rb.fd(1) * mm.fd2()}, {rb.fs(0) * mm.fs1(), rb.fs(1) * mm.fs2()}};
    }
    if (truth.p3 * (truth.p1 - truth.p3) > truth.p2 * truth.p2) {
      std::array<double, 2> d{};
      for (int i = 0; i < 2; ++i) {
        d[i] = pl.brake().damping() + truth.fd[i] +
               (pl.ideal() ? 0.0 : truth.fs[i] / pl.coulomb_smoothing());
      }
      const double lambda = stiffest_rate(truth, d);
      const double h = dt / pl.substeps();
      const double max_step = dp5 ? kDp5MaxStep : kRk4MaxStep;
      if (h * lambda > max_step) {
        double need = std::ceil(dt * lambda / max_step);
        if (dp5) need = std::exp2(std::ceil(std::log2(need)));
        // Beyond the field's bound (1000; 512 for DP5) no sub-step count will do.
        const double most = dp5 ? 512 : 1000;
        const std::string fix =
            need <= most ? "expected substeps >= " + str(need) + " (or a wider"
                         : "more sub-steps than plant.substeps allows (" + str(most) +
                               "); expected a wider";
        k.fail("plant.substeps",
               std::string("the finest sub-step of run.dt_s / substeps = ") + str(h) +
                   " s against the stiffest rate of the plant's brake and friction, " +
                   str(lambda) +
                   " 1/s (brake.damping + f_d + f_s / coulomb_smoothing over the inertia), is " +
                   str(h * lambda) + "; " + (dp5 ? "DP5" : "RK4") + " needs at most " +
                   str(max_step) + ": " + fix +
                   " plant.coulomb_smoothing, less plant.brake.damping)");
      }
    } else {
      k.fail("plant.mismatch", "the true plant's M(q) is not positive definite: need "
                               "p3 (p1 - p3) > p2^2 after the mismatch");
    }
  }
  // The position quantum and noise of the sensors, in rad: beyond 0.01 rad the velocity estimate
  // (a backward difference over dt) is noise far beyond anything the arm does, and the classifier's
  // travel limits (counts of it) exceed the motions it tells apart.
  for (int i = 0; i < n && !se.ideal(); ++i) {
    const double count = se.noise_scale() * 2.0 * M_PI / (se.encoder_counts() * se.gear_ratio(i));
    if (count > 0.01) {
      k.fail("plant.sensors.gear_ratio",
             "noise_scale / (encoder_counts x gear_ratio) makes one count " + str(count) +
                 " rad on joint " + str(i + 1) + "; expected at most 0.01 rad");
    } else if (count * se.noise_counts() > 0.01) {
      k.fail("plant.sensors.noise_counts",
             "noise_scale x noise_counts is " + str(count * se.noise_counts()) +
                 " rad of position noise on joint " + str(i + 1) + "; expected at most 0.01 rad");
    }
  }

  for (int i = 0; i < c.faults_size(); ++i) {
    const auto& f = c.faults(i);
    const std::string p = "faults[" + std::to_string(i) + "]";
    k.require(f.has_joint() && f.joint() >= 1 && f.joint() <= n, p + ".joint",
              "expected a joint in 1.." + std::to_string(n) +
                  (f.has_joint() ? ", got " + std::to_string(f.joint()) : ", got none"));
    k.require(f.type() != config::FAULT_TYPE_UNSPECIFIED, p + ".type",
              "expected FREE_SWINGING, LOCKED, RAMP or SATURATED");
    if (f.has_onset_s() && f.onset_s() > run.duration_s()) {
      k.fail(p + ".onset_s", "expected an onset within the run (run.duration_s " +
                                 str(run.duration_s()) + "), got " + str(f.onset_s()));
    }
  }

  // The estimators integrate by explicit Euler at dt: the seed observer's proportional term
  // (K0 + I) e of eq. (14) and the momentum observer's z' = K_I (zeta - z) are stable only
  // while their gain times dt is below 2.
  const auto& id = c.identifier();
  for (int i = 0; i < n; ++i) {
    if ((id.k0(i) + 1) * dt >= 2) {
      k.fail("identifier.k0", "expected (k0 + 1) run.dt_s < 2 (explicit Euler of eq. 14), got " +
                                  str((id.k0(i) + 1) * dt) + " on joint " + str(i + 1));
    }
    if (id.momentum_gain(i) * dt >= 2) {
      k.fail("identifier.momentum_gain", "expected momentum_gain run.dt_s < 2 (explicit Euler), "
                                         "got " + str(id.momentum_gain(i) * dt) + " on joint " +
                                             str(i + 1));
    }
  }

  const auto& su = c.supervisor();
  const auto& cl = su.classifier();
  k.require(cl.max_window_s() >= cl.min_window_s(), "supervisor.classifier.max_window_s",
            "expected at least min_window_s (" + str(cl.min_window_s()) + "), got " +
                str(cl.max_window_s()));
  k.require(cl.max_window_s() >= cl.locked_min_window_s(), "supervisor.classifier.max_window_s",
            "expected at least locked_min_window_s (" + str(cl.locked_min_window_s()) +
                ": the window locked and unknown need), got " + str(cl.max_window_s()));
  const double samples = window_samples(cl.max_window_s(), dt, cl.decimation());
  const double bytes = classifier_bytes(n, samples);
  if (samples > kMaxWindowSamples) {
    k.fail("supervisor.classifier.max_window_s",
           "a window of " + str(samples) + " samples (max_window_s / (run.dt_s x decimation)), " +
               str(bytes / 1e6) + " MB, evaluated whole every classify period; expected at most " +
               str(kMaxWindowSamples) + " samples (a longer decimation or a shorter window)");
  } else if (bytes > run_memory_limit()) {
    k.fail("supervisor.classifier.max_window_s",
           "the run would allocate " + str(bytes / 1e6) + " MB for the classifier's window; " +
               "expected at most " + str(run_memory_limit() / 1e6) + " MB");
  }
  if (su.release_probe_fs() > 0) {
    k.require(su.release_probe_min_fs() < su.release_probe_fs(), "supervisor.release_probe_min_fs",
              "expected below release_probe_fs (" + str(su.release_probe_fs()) +
                  ": the weakest clamp the probe reveals), got " + str(su.release_probe_min_fs()));
    k.require(su.release_probe_fs() > 1, "supervisor.release_probe_fs",
              "expected above 1 (a healthy actuator's probe must overcome the joint's friction), "
              "got " + str(su.release_probe_fs()));
    const auto& rbf = c.robot();
    const auto& lim = c.controller().torque_limit();
    for (int i = 0; i < n && i < rbf.fs_size() && i < lim.size(); ++i) {
      const double probe = su.release_probe_fs() * rbf.fs(i);
      k.require(rbf.fs(i) > 0, "robot.fs", "the release probe is sized from f_s: expected it above 0 "
                "for joint " + str(i + 1) + " (or supervisor.release_probe_fs 0)");
      k.require(probe < lim[i], "supervisor.release_probe_fs",
                "the probe of joint " + str(i + 1) + " (" + str(probe) +
                    " N*m) must be below controller.torque_limit (" + str(lim[i]) +
                    ": the controller would clamp it)");
    }
  }
  k.require(c.dds().service_timeout_ms() >= c.dds().heartbeat_period_ms(),
            "dds.service_timeout_ms",
            "expected at least dds.heartbeat_period_ms (" + str(c.dds().heartbeat_period_ms()) +
                "), got " + str(c.dds().service_timeout_ms()));
  std::array<bool, 8> ruled{};
  for (int i = 0; i < su.responses_size(); ++i) {
    const auto& r = su.responses(i);
    const std::string p = "supervisor.responses[" + std::to_string(i) + "]";
    k.require(r.fault_class() != config::CLASS_UNSPECIFIED, p + ".fault_class", "expected a class");
    k.require(r.action() != config::ACTION_UNSPECIFIED, p + ".action", "expected an action");
    k.require(r.severity() != config::SEVERITY_UNSPECIFIED, p + ".severity",
              "expected INFO, WARNING or CRITICAL");
    const int cls = static_cast<int>(r.fault_class());
    if (cls > 0 && cls < static_cast<int>(ruled.size())) {
      k.require(!ruled[cls], p + ".fault_class",
                "a second rule for " + config::FaultClass_Name(r.fault_class()));
      ruled[cls] = true;
    }
  }
}

// "1", "2,3": CPU numbers 0 to 1023, comma-separated, each once; "" or "any": the empty list
// (any CPU).
bool parse_cpu_list(const std::string& text, std::vector<int>& out) {
  out.clear();
  if (text.empty() || text == "any") return true;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    if (item.empty() || item.size() > 4 || item.find_first_not_of("0123456789") != std::string::npos) return false;
    const int c = std::stoi(item);
    if (c > 1023 || std::find(out.begin(), out.end(), c) != out.end()) return false;
    out.push_back(c);
  }
  return text.back() != ',';
}

}  // namespace

SystemParams ConfigBuilder::build() const {
  const Config c = config();
  const int n = 2;  // the only built-in robot is the two-link WAM
  Checker k(*this, n);
  k.fields(c, "", false);
  // The checks across fields read fields the pass above found valid.
  if (k.ok()) check_across_fields(k, c, n);
  const auto& run = c.run();
  const auto& rb = c.robot();
  const auto& pl = c.plant();
  const auto& mm = pl.mismatch();
  const auto& se = pl.sensors();
  const auto& fdef = c.fault_defaults();
  const auto& co = c.controller();
  const auto& de = c.detector();
  const auto& id = c.identifier();
  const auto& su = c.supervisor();
  const auto& cl = su.classifier();
  RunMode mode = RunMode::kLockstep;
  k.require(parse_run_mode(run.mode(), mode), "run.mode",
            "unknown mode '" + run.mode() + "' (expected: lockstep, realtime)");
  const auto& rt = c.realtime();
  k.require(rt.policy() == "fifo" || rt.policy() == "other", "realtime.policy",
            "unknown policy '" + rt.policy() + "' (expected: fifo, other)");
  const auto cpu_list = [&](const std::string& text, const char* field) {
    std::vector<int> out;
    k.require(parse_cpu_list(text, out), field,
              "expected CPU numbers 0 to 1023, comma-separated (e.g. \"1\" or \"2,3\"), or \"any\", got '" +
                  text + "'");
    return out;
  };
  const std::vector<int> cpus = cpu_list(rt.cpus(), "realtime.cpus");
  const std::vector<int> watch_cpus = cpu_list(rt.watch_cpus(), "realtime.watch_cpus");
  k.require(rt.loop_priority() >= rt.priority(), "realtime.loop_priority",
            "must be at least realtime.priority (" + std::to_string(rt.priority()) + "), got " +
                std::to_string(rt.loop_priority()));
  k.require(rt.watch_priority() <= rt.priority(), "realtime.watch_priority",
            "must be at most realtime.priority (" + std::to_string(rt.priority()) + "), got " +
                std::to_string(rt.watch_priority()));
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
  pp.integrator = core_plant_integrator(pl.integrator());
  pp.substeps = pl.substeps();
  pp.tolerance = pl.tolerance();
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
    spec.type = core_fault_type(f.type());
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
  s.identifier.method = core_identifier_method(id.method());
  s.identifier.k0 = to_vec(id.k0());
  s.identifier.k1 = to_vec(id.k1());
  s.identifier.momentum_gain = to_vec(id.momentum_gain());
  s.identifier_always_on = core_identifier_always_on(id.start());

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
  cf.friction_fit_after_s = cl.friction_fit_after_s();
  cf.friction_min_t_stat = cl.friction_min_t_stat();
  cf.coulomb_smoothing = s.model_coulomb_smoothing;
  cf.locked_creep_travels = cl.locked_creep_travels();
  cf.locked_creep_smoothing_s = cl.locked_creep_smoothing_s();
  cf.locked_creep_friction_margin = cl.locked_creep_friction_margin();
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
      cf.noise_floor[i] = sen.ideal ? 0.0 : cl.noise_floor_fs_fraction() * s.model.fs[i];
      cf.friction_viscous[i] = s.model.fd[i];
      cf.friction_coulomb[i] = s.model.fs[i];
      cf.position_noise[i] =
          sen.ideal ? 0.0 : std::sqrt(sen.noise_std[i] * sen.noise_std[i] + q * q / 12);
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
  sp.release_probe_fs = su.release_probe_fs();
  sp.release_probe_min_fs = su.release_probe_min_fs();
  sp.stop_time_s = co.stop_time_s();
  sp.coulomb_smoothing = s.model_coulomb_smoothing;
  sp.ramp_min_slope = cl.ramp_min_slope();
  cf.bic_penalty = cl.bic_penalty();
  for (auto& r : sp.rules) r = ResponseRule{Action::kControlledStop, Severity::kCritical};
  for (const auto& r : su.responses()) {
    sp.rules[static_cast<int>(core_fault_class(r.fault_class()))] =
        ResponseRule{core_action(r.action()), core_severity(r.severity())};
  }
  s.mode = mode;
  s.command_miss_limit = c.plant().command_miss_limit();
  s.dds_domain = c.dds().domain();
  s.dds_profile_file = c.dds().profile_file();
  s.dds_security_dir = c.dds().security_dir();
  s.heartbeat_period_s = c.dds().heartbeat_period_ms() * 1e-3;
  // At or below the heartbeat period it means every beat at that period (README).
  s.streaming_heartbeat_period_s =
      std::max(c.dds().streaming_heartbeat_period_ms(), c.dds().heartbeat_period_ms()) * 1e-3;
  s.service_timeout_s = c.dds().service_timeout_ms() * 1e-3;
  s.realtime.fifo = rt.policy() == "fifo";
  s.realtime.priority = rt.priority();
  s.realtime.lock_memory = rt.lock_memory();
  s.realtime.lock_on_fault = rt.lock_on_fault();
  s.realtime.thread_stack_kib = rt.thread_stack_kib();
  s.realtime.loop_priority = rt.loop_priority();
  s.realtime.watch_priority = rt.watch_priority();
  s.realtime.cpus = cpus;
  s.realtime.watch_cpus = watch_cpus;
  if (const std::string unset = unset_params(s); !unset.empty()) {
    throw std::logic_error("configuration: build() left unset: " + unset);
  }
  return s;
}

SystemParams default_params() { return ConfigBuilder().build(); }

double estimated_run_bytes(const SystemParams& p) {
  const ClassifierParams& c = p.supervisor.classifier;
  return classifier_bytes(static_cast<int>(p.plant.q0.size()),
                          window_samples(c.max_window_s, c.dt, c.decimation));
}

std::string unset_params(const SystemParams& p) {
  std::string out;
  const int n = static_cast<int>(p.plant.q0.size());
  auto number = [&](const char* name, double v) {
    if (std::isnan(v)) out += (out.empty() ? "" : ", ") + std::string(name);
  };
  auto count = [&](const char* name, int64_t v) {
    if (v < 0) out += (out.empty() ? "" : ", ") + std::string(name);
  };
  auto joints = [&](const char* name, const Vec& v) {
    bool bad = v.size() != n || n == 0;
    for (int i = 0; i < v.size(); ++i) bad |= std::isnan(v[i]);
    if (bad) out += (out.empty() ? "" : ", ") + std::string(name);
  };
  auto first_n = [&](const char* name, const std::array<double, kMaxJoints>& a) {
    for (int i = 0; i < n && i < kMaxJoints; ++i) {
      if (std::isnan(a[i])) {
        out += (out.empty() ? "" : ", ") + std::string(name);
        return;
      }
    }
  };
  number("duration_s", p.duration_s);
  number("dt", p.dt);
  count("steps", p.steps);
  number("model.p1", p.model.p1);
  number("model.p2", p.model.p2);
  number("model.p3", p.model.p3);
  for (double v : {p.model.fd[0], p.model.fd[1], p.model.fs[0], p.model.fs[1]}) {
    number("model.fd/fs", v);
  }
  number("truth.p1", p.truth.p1);
  number("truth.p2", p.truth.p2);
  number("truth.p3", p.truth.p3);
  for (double v : {p.truth.fd[0], p.truth.fd[1], p.truth.fs[0], p.truth.fs[1]}) {
    number("truth.fd/fs", v);
  }
  number("coulomb_smoothing", p.coulomb_smoothing);
  number("model_coulomb_smoothing", p.model_coulomb_smoothing);
  const PlantParams& pl = p.plant;
  number("plant.dt", pl.dt);
  count("plant.substeps", pl.substeps);
  if (pl.integrator == PlantIntegrator::kDp5) number("plant.tolerance", pl.tolerance);
  joints("plant.q0", pl.q0);
  joints("plant.dq0", pl.dq0);
  joints("plant.brake.max_torque", pl.brake.max_torque);
  number("plant.brake.damping", pl.brake.damping);
  number("plant.brake.hold_speed", pl.brake.hold_speed);
  joints("plant.sensors.quantum", pl.sensors.quantum);
  joints("plant.sensors.noise_std", pl.sensors.noise_std);
  number("plant.sensors.velocity_cutoff_hz", pl.sensors.velocity_cutoff_hz);
  const ControllerParams& co = p.controller;
  number("controller.dt", co.dt);
  joints("controller.kp", co.kp);
  joints("controller.kd", co.kd);
  joints("controller.torque_limit", co.torque_limit);
  number("controller.amplitude", co.amplitude);
  number("controller.frequency", co.frequency);
  number("controller.stop_time_s", co.stop_time_s);
  number("controller.time_scale_rate", co.time_scale_rate);
  const DetectorParams& de = p.detector;
  number("detector.dt", de.dt);
  number("detector.alpha", de.alpha);
  number("detector.beta", de.beta);
  joints("detector.mu", de.mu);
  count("detector.persistence", de.persistence);
  count("detector.isolation_window_steps", de.isolation_window_steps);
  count("detector.isolation_persistence", de.isolation_persistence);
  const IdentifierParams& id = p.identifier;
  number("identifier.dt", id.dt);
  joints("identifier.k0", id.k0);
  joints("identifier.k1", id.k1);
  joints("identifier.momentum_gain", id.momentum_gain);
  const SupervisorParams& su = p.supervisor;
  number("supervisor.dt", su.dt);
  count("supervisor.latency_steps", su.latency_steps);
  count("supervisor.classify_period_steps", su.classify_period_steps);
  number("supervisor.min_time_scale", su.min_time_scale);
  number("supervisor.commit_probability", su.commit_probability);
  count("supervisor.commit_after", su.commit_after);
  number("supervisor.revise_probability", su.revise_probability);
  count("supervisor.revise_after", su.revise_after);
  number("supervisor.candidate_min_probability", su.candidate_min_probability);
  number("supervisor.release_after_s", su.release_after_s);
  number("supervisor.rest_speed", su.rest_speed);
  number("supervisor.release_probe_fs", su.release_probe_fs);
  number("supervisor.release_probe_min_fs", su.release_probe_min_fs);
  first_n("supervisor.watch_travel", su.watch_travel);
  number("supervisor.stop_time_s", su.stop_time_s);
  number("supervisor.coulomb_smoothing", su.coulomb_smoothing);
  number("supervisor.ramp_min_slope", su.ramp_min_slope);
  number("supervisor.amplitude", su.amplitude);
  number("supervisor.frequency", su.frequency);
  const ClassifierParams& cl = su.classifier;
  number("classifier.dt", cl.dt);
  number("classifier.settle_s", cl.settle_s);
  number("classifier.min_window_s", cl.min_window_s);
  number("classifier.max_window_s", cl.max_window_s);
  count("classifier.decimation", cl.decimation);
  number("classifier.abs_tolerance", cl.abs_tolerance);
  first_n("classifier.noise_floor", cl.noise_floor);
  number("classifier.rel_tolerance", cl.rel_tolerance);
  number("classifier.ramp_min_t_stat", cl.ramp_min_t_stat);
  number("classifier.saturation_min_fraction", cl.saturation_min_fraction);
  number("classifier.locked_max_speed", cl.locked_max_speed);
  number("classifier.locked_min_tau_std", cl.locked_min_tau_std);
  first_n("classifier.locked_max_travel", cl.locked_max_travel);
  first_n("classifier.locked_onset_speed", cl.locked_onset_speed);
  number("classifier.locked_min_window_s", cl.locked_min_window_s);
  number("classifier.bic_penalty", cl.bic_penalty);
  number("classifier.ramp_min_slope", cl.ramp_min_slope);
  number("classifier.ramp_exclusion_z", cl.ramp_exclusion_z);
  number("classifier.ramp_max_onset_lead_s", cl.ramp_max_onset_lead_s);
  number("classifier.ramp_max_slope", cl.ramp_max_slope);
  number("classifier.friction_fit_after_s", cl.friction_fit_after_s);
  number("classifier.friction_min_t_stat", cl.friction_min_t_stat);
  number("classifier.coulomb_smoothing", cl.coulomb_smoothing);
  number("classifier.locked_creep_travels", cl.locked_creep_travels);
  number("classifier.locked_creep_smoothing_s", cl.locked_creep_smoothing_s);
  number("classifier.locked_creep_friction_margin", cl.locked_creep_friction_margin);
  first_n("classifier.friction_viscous", cl.friction_viscous);
  first_n("classifier.friction_coulomb", cl.friction_coulomb);
  first_n("classifier.position_noise", cl.position_noise);
  count("command_miss_limit", p.command_miss_limit);
  count("dds_domain", p.dds_domain);
  number("heartbeat_period_s", p.heartbeat_period_s);
  number("streaming_heartbeat_period_s", p.streaming_heartbeat_period_s);
  number("service_timeout_s", p.service_timeout_s);
  count("realtime.priority", p.realtime.priority);
  count("realtime.thread_stack_kib", p.realtime.thread_stack_kib);
  count("realtime.loop_priority", p.realtime.loop_priority);
  count("realtime.watch_priority", p.realtime.watch_priority);
  return out;
}

bool valid_utf8(const std::string& s) {
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  for (size_t i = 0; i < n;) {
    const unsigned char c = b[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    int len = 0;
    uint32_t cp = 0, min = 0;
    if ((c & 0xE0) == 0xC0) {
      len = 2, cp = c & 0x1F, min = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      len = 3, cp = c & 0x0F, min = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      len = 4, cp = c & 0x07, min = 0x10000;
    } else {
      return false;
    }
    if (i + len > n) return false;
    for (int j = 1; j < len; ++j) {
      if ((b[i + j] & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (b[i + j] & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += len;
  }
  return true;
}

std::string printable(const std::string& s) {
  const bool utf8 = valid_utf8(s);
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f || (c >= 0x80 && !utf8)) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", c);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out;
}

// The tables: one row per value of the configuration's enum, UNSPECIFIED excluded.
namespace {

template <typename From, typename To, size_t N>
To lookup(const std::array<std::pair<From, To>, N>& table, From v, const pb::EnumDescriptor* d) {
  for (const auto& [from, to] : table) {
    if (from == v) return to;
  }
  const auto* e = d->FindValueByNumber(static_cast<int>(v));
  throw ConfigError(d->name() + " " + (e ? e->name() : std::to_string(static_cast<int>(v))) +
                    " has no meaning here");
}

constexpr std::array<std::pair<config::FaultType, FaultType>, 4> kFaultTypeTable{{
    {config::FREE_SWINGING, FaultType::kFreeSwinging},
    {config::LOCKED, FaultType::kLocked},
    {config::RAMP, FaultType::kRamp},
    {config::SATURATED, FaultType::kSaturated},
}};
constexpr std::array<std::pair<config::FaultClass, FaultClass>, 5> kFaultClassTable{{
    {config::CLASS_FREE_SWINGING, FaultClass::kFreeSwinging},
    {config::CLASS_LOCKED, FaultClass::kLocked},
    {config::CLASS_RAMP, FaultClass::kRamp},
    {config::CLASS_SATURATED, FaultClass::kSaturated},
    {config::CLASS_UNKNOWN, FaultClass::kUnknown},
}};
constexpr std::array<std::pair<config::Action, Action>, 6> kActionTable{{
    {config::BRAKE_HOLD, Action::kBrakeHold},
    {config::CUT_BRAKE_STOP, Action::kCutBrakeStop},
    {config::DERATE, Action::kDerate},
    {config::CONTINUE_HEALTHY, Action::kContinueHealthy},
    {config::CONTROLLED_STOP, Action::kControlledStop},
    {config::NONE, Action::kNone},
}};
constexpr std::array<std::pair<config::Severity, Severity>, 3> kSeverityTable{{
    {config::INFO, Severity::kInfo},
    {config::WARNING, Severity::kWarning},
    {config::CRITICAL, Severity::kCritical},
}};
constexpr std::array<std::pair<config::IdentifierMethod, IdentifierMethod>, 2> kMethodTable{{
    {config::SEED_OBSERVER, IdentifierMethod::kSeedObserver},
    {config::MOMENTUM_OBSERVER, IdentifierMethod::kMomentumObserver},
}};
constexpr std::array<std::pair<config::PlantIntegrator, PlantIntegrator>, 2> kIntegratorTable{{
    {config::RK4, PlantIntegrator::kRk4},
    {config::DP5, PlantIntegrator::kDp5},
}};
constexpr std::array<std::pair<config::IdentifierStart, bool>, 2> kStartTable{{
    {config::AT_DETECTION, false},
    {config::ALWAYS, true},
}};

}  // namespace

FaultType core_fault_type(config::FaultType t) {
  return lookup(kFaultTypeTable, t, config::FaultType_descriptor());
}
FaultClass core_fault_class(config::FaultClass c) {
  return lookup(kFaultClassTable, c, config::FaultClass_descriptor());
}
Action core_action(config::Action a) { return lookup(kActionTable, a, config::Action_descriptor()); }
Severity core_severity(config::Severity s) {
  return lookup(kSeverityTable, s, config::Severity_descriptor());
}
IdentifierMethod core_identifier_method(config::IdentifierMethod m) {
  return lookup(kMethodTable, m, config::IdentifierMethod_descriptor());
}
PlantIntegrator core_plant_integrator(config::PlantIntegrator m) {
  return lookup(kIntegratorTable, m, config::PlantIntegrator_descriptor());
}
bool core_identifier_always_on(config::IdentifierStart s) {
  return lookup(kStartTable, s, config::IdentifierStart_descriptor());
}

}  // namespace rfdi
