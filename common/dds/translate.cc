#include "common/dds/translate.h"

#include <algorithm>
#include <cmath>

namespace rfdi::dds {
namespace {

void put(const Vec& v, std::vector<double>& out) {
  out.resize(static_cast<size_t>(v.size()));
  for (int i = 0; i < v.size(); ++i) out[i] = v[i];
}
void put(const JointMask& b, int n, std::vector<bool>& out) {
  out.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) out[i] = b[i];
}

// Reads a joint vector; the reason it is wrong, or "".
std::string get(const std::vector<double>& in, int n, const char* field, Vec& out) {
  if (static_cast<int>(in.size()) != n) {
    return std::string(field) + ": " + std::to_string(in.size()) + " values, expected " +
           std::to_string(n) + " (one per joint)";
  }
  out.resize(n);
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(in[i])) return std::string(field) + "[" + std::to_string(i + 1) + "] is not finite";
    out[i] = in[i];
  }
  return {};
}
std::string get(const std::vector<bool>& in, int n, const char* field, JointMask& out) {
  if (static_cast<int>(in.size()) != n) {
    return std::string(field) + ": " + std::to_string(in.size()) + " values, expected " +
           std::to_string(n);
  }
  out.fill(false);
  for (int i = 0; i < n; ++i) out[i] = in[i];
  return {};
}
std::string finite(double v, const char* field) {
  return std::isfinite(v) ? std::string() : std::string(field) + " is not finite";
}
std::string step(int64_t k) {
  return k >= 0 ? std::string() : "step " + std::to_string(k) + " is negative";
}
// Chains checks: the first failure wins.
template <typename... R>
std::string first(const R&... r) {
  std::string out;
  ((out.empty() && !r.empty() ? (void)(out = r) : (void)0), ...);
  return out;
}
// A 1-based joint on the wire (0 allowed when `arm` says so) to 0-based (-1: the arm).
std::string joint_in(unsigned joint, int n, bool arm, int& out) {
  if ((joint == 0 && arm) || (joint >= 1 && static_cast<int>(joint) <= n)) {
    out = static_cast<int>(joint) - 1;
    return {};
  }
  return "joint " + std::to_string(joint) + " outside 1.." + std::to_string(n);
}
uint16_t joint_out(int j) { return static_cast<uint16_t>(j < 0 ? 0 : j + 1); }

}  // namespace

void to_msg(const JointSample& s, msg::JointState& m) {
  m.k(s.k);
  m.t(s.t);
  put(s.q, m.q());
  put(s.dq, m.dq());
  put(s.tau_applied, m.tau_applied());
}

std::string from_msg(const msg::JointState& m, int n, JointSample& s) {
  s.k = m.k();
  s.t = m.t();
  return first(step(m.k()), finite(m.t(), "t"), get(m.q(), n, "q", s.q), get(m.dq(), n, "dq", s.dq),
               get(m.tau_applied(), n, "tau_applied", s.tau_applied));
}

void to_msg(const PlantTruth& s, msg::PlantTruth& m) {
  const int n = static_cast<int>(s.q.size());
  m.k(s.k);
  m.t(s.t);
  put(s.q, m.q());
  put(s.dq, m.dq());
  put(s.ddq, m.ddq());
  put(s.zeta, m.zeta());
  put(s.zeta_bar, m.zeta_bar());
  put(s.brake_torque, m.brake_torque());
  put(s.fault_active, n, m.fault_active());
  put(s.held, n, m.held());
}

std::string from_msg(const msg::PlantTruth& m, int n, PlantTruth& s) {
  s.k = m.k();
  s.t = m.t();
  return first(step(m.k()), finite(m.t(), "t"), get(m.q(), n, "q", s.q), get(m.dq(), n, "dq", s.dq),
               get(m.ddq(), n, "ddq", s.ddq), get(m.zeta(), n, "zeta", s.zeta),
               get(m.zeta_bar(), n, "zeta_bar", s.zeta_bar),
               get(m.brake_torque(), n, "brake_torque", s.brake_torque),
               get(m.fault_active(), n, "fault_active", s.fault_active),
               get(m.held(), n, "held", s.held));
}

void to_msg(const TorqueStep& s, msg::TorqueCommand& m) {
  const int n = static_cast<int>(s.cmd.tau.size());
  m.k(s.cmd.k);
  put(s.cmd.tau, m.tau());
  put(s.cmd.brake, n, m.brake());
  put(s.cmd.power_off, n, m.power_off());
  m.mode(static_cast<msg::ControlMode>(s.cmd.mode));
  m.time_scale(s.cmd.time_scale);
  put(s.q_ref, m.q_ref());
  m.actions().resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) m.actions()[i] = static_cast<msg::JointAction>(s.in_force.joint[i]);
  m.stop(s.in_force.stop);
}

std::string from_msg(const msg::TorqueCommand& m, int n, TorqueStep& s) {
  s.cmd.k = m.k();
  std::string why =
      first(step(m.k()), get(m.tau(), n, "tau", s.cmd.tau), get(m.brake(), n, "brake", s.cmd.brake),
            get(m.power_off(), n, "power_off", s.cmd.power_off),
            finite(m.time_scale(), "time_scale"), get(m.q_ref(), n, "q_ref", s.q_ref));
  if (!why.empty()) return why;
  if (m.mode() > msg::HOLDING) return "mode " + std::to_string(m.mode()) + " unknown";
  s.cmd.mode = static_cast<ControlMode>(m.mode());
  s.cmd.time_scale = m.time_scale();
  if (static_cast<int>(m.actions().size()) != n) return "actions: wrong joint count";
  for (int i = 0; i < n; ++i) {
    if (m.actions()[i] > msg::CUT_BRAKE) return "actions: unknown joint action";
    s.in_force.joint[i] = static_cast<JointAction>(m.actions()[i]);
  }
  s.in_force.stop = m.stop();
  s.in_force.time_scale = m.time_scale();
  return {};
}

void to_msg(const DetectorResult& r, const Vec& mu, msg::Residual& m) {
  const int n = static_cast<int>(r.eps.size());
  m.k(r.k);
  put(r.eps, m.eps());
  put(r.dead_zone, m.dead_zone());
  put(mu, m.mu());
  put(r.detected, n, m.detected());
  put(r.new_detection, n, m.new_detection());
}

std::string from_msg(const msg::Residual& m, int n, DetectorResult& r) {
  r.k = m.k();
  Vec mu;
  return first(step(m.k()), get(m.eps(), n, "eps", r.eps),
               get(m.dead_zone(), n, "dead_zone", r.dead_zone), get(m.mu(), n, "mu", mu),
               get(m.detected(), n, "detected", r.detected),
               get(m.new_detection(), n, "new_detection", r.new_detection));
}

void to_msg(const Signature& s, IdentifierMethod method, msg::FaultSignature& m) {
  m.k(s.k);
  m.active(s.active);
  m.method(static_cast<msg::IdentifierMethod>(method));
  put(s.zeta_hat, m.zeta_hat());
  put(s.zeta_tau, m.zeta_tau());
  put(s.e, m.e());
}

std::string from_msg(const msg::FaultSignature& m, int n, Signature& s, IdentifierMethod& method) {
  s.k = m.k();
  s.active = m.active();
  if (m.method() > msg::MOMENTUM_OBSERVER) return "method " + std::to_string(m.method()) + " unknown";
  method = static_cast<IdentifierMethod>(m.method());
  return first(step(m.k()), get(m.zeta_hat(), n, "zeta_hat", s.zeta_hat),
               get(m.zeta_tau(), n, "zeta_tau", s.zeta_tau), get(m.e(), n, "e", s.e));
}

void to_msg(const Diagnosis& d, uint32_t index, msg::FaultDiagnosis& m) {
  m.index(index);
  m.joint(joint_out(d.joint));
  m.cls(static_cast<msg::FaultClass>(d.cls));
  m.k(d.k);
  m.t(d.t);
  const ClassFit& f = d.fit;
  m.confidence(f.confidence);
  m.slope(f.slope);
  m.ramp_start(f.ramp_start);
  m.tau_max(f.tau_max);
  m.window_s(f.window_s);
  m.tolerance(f.tolerance);
  m.rms_free(f.rms_free);
  m.rms_ramp(f.rms_ramp);
  m.rms_saturated(f.rms_saturated);
  m.t_stat(f.t_stat);
  m.n_eff(f.n_eff);
  m.travel(f.travel);
  m.candidates().assign(f.candidates.begin(), f.candidates.end());
  m.committed(d.committed());
}

std::string from_msg(const msg::FaultDiagnosis& m, int n, Diagnosis& d) {
  if (m.cls() > msg::UNDETERMINED) return "class " + std::to_string(m.cls()) + " unknown";
  if (m.candidates().size() != static_cast<size_t>(kFaultClassCount)) {
    return "candidates: " + std::to_string(m.candidates().size()) + " values, expected " +
           std::to_string(kFaultClassCount);
  }
  for (double x : m.candidates()) {
    if (!std::isfinite(x) || x < 0 || x > 1) return "candidates: a probability outside [0, 1]";
  }
  std::string why = first(joint_in(m.joint(), n, false, d.joint), step(m.k()), finite(m.t(), "t"));
  if (!why.empty()) return why;
  d.cls = static_cast<FaultClass>(m.cls());
  d.k = m.k();
  d.t = m.t();
  ClassFit& f = d.fit;
  f = ClassFit{};
  f.cls = d.cls;
  f.confidence = m.confidence();
  f.slope = m.slope();
  f.ramp_start = m.ramp_start();
  f.tau_max = m.tau_max();
  f.window_s = m.window_s();
  f.tolerance = m.tolerance();
  f.rms_free = m.rms_free();
  f.rms_ramp = m.rms_ramp();
  f.rms_saturated = m.rms_saturated();
  f.t_stat = m.t_stat();
  f.n_eff = m.n_eff();
  f.travel = m.travel();
  std::copy(m.candidates().begin(), m.candidates().end(), f.candidates.begin());
  // The evidence may be NaN legitimately (a fit that was not possible); the class and the
  // parameters it names may not.
  if (d.cls == FaultClass::kRamp) return first(finite(f.slope, "slope"), finite(f.ramp_start, "ramp_start"));
  if (d.cls == FaultClass::kSaturated) return finite(f.tau_max, "tau_max");
  return {};
}

void to_msg(const AccommodationEvent& e, int n, msg::AccommodationCommand& m) {
  m.seq(e.seq);
  m.decided_step(e.decided_step);
  m.apply_step(e.cmd.apply_step);
  m.joint().resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) m.joint()[i] = static_cast<msg::JointAction>(e.cmd.joint[i]);
  m.time_scale(e.cmd.time_scale);
  m.stop(e.cmd.stop);
  m.reason(e.reason.substr(0, 255));
}

std::string from_msg(const msg::AccommodationCommand& m, int n, AccommodationEvent& e) {
  if (m.seq() == 0) return "seq 0 (commands count from 1)";
  if (static_cast<int>(m.joint().size()) != n) {
    return "joint: " + std::to_string(m.joint().size()) + " actions, expected " + std::to_string(n);
  }
  if (!std::isfinite(m.time_scale()) || m.time_scale() <= 0 || m.time_scale() > 1) {
    return "time_scale " + std::to_string(m.time_scale()) + " outside (0, 1]";
  }
  e.seq = m.seq();
  e.decided_step = m.decided_step();
  e.cmd = AccommodationCommand{};
  e.cmd.apply_step = m.apply_step();
  for (int i = 0; i < n; ++i) {
    if (m.joint()[i] > msg::CUT_BRAKE) return "joint: unknown action";
    e.cmd.joint[i] = static_cast<JointAction>(m.joint()[i]);
  }
  e.cmd.time_scale = m.time_scale();
  e.cmd.stop = m.stop();
  e.reason = m.reason().to_string();
  return first(step(m.decided_step()), step(m.apply_step()));
}

void to_msg(const AlertEvent& e, msg::Alert& m) {
  const Alert& a = e.alert;
  m.id(a.id);
  m.severity(static_cast<msg::Severity>(a.severity));
  m.joint(joint_out(a.joint));
  m.cls(static_cast<msg::FaultClass>(a.cls));
  m.k(a.k);
  m.t(a.t);
  m.text(a.text.substr(0, 255));
  m.response(static_cast<msg::ResponseAction>(a.response));
  m.applied(a.applied);
  m.acknowledged(a.acknowledged);
  m.acknowledged_by(e.acknowledged_by.substr(0, 63));
  m.source(e.source.substr(0, 31));
  m.response_index(a.response_index);
  m.response_joint(joint_out(e.response.joint));
  m.response_apply_step(e.response.apply_step);
  m.response_time_scale(e.response.time_scale);
  m.response_provisional(e.response.provisional);
}

std::string from_msg(const msg::Alert& m, int n, AlertEvent& e) {
  Alert& a = e.alert;
  if (m.id() == 0) return "id 0";
  if (m.severity() > msg::CRITICAL) return "severity unknown";
  if (m.cls() > msg::UNDETERMINED) return "class unknown";
  if (m.response() > msg::RELEASE_WATCH) return "response unknown";
  std::string why = first(joint_in(m.joint(), n, true, a.joint), step(m.k()), finite(m.t(), "t"));
  if (!why.empty()) return why;
  a.id = m.id();
  a.severity = static_cast<Severity>(m.severity());
  a.cls = static_cast<FaultClass>(m.cls());
  a.k = m.k();
  a.t = m.t();
  a.text = m.text().to_string();
  a.response = static_cast<Action>(m.response());
  a.applied = m.applied();
  a.acknowledged = m.acknowledged();
  a.response_index = m.response_index();
  e.acknowledged_by = m.acknowledged_by().to_string();
  e.source = m.source().to_string();
  e.response = Response{};
  if (a.response_index < 0) return {};
  why = joint_in(m.response_joint(), n, true, e.response.joint);
  if (!why.empty()) return "response_" + why;
  e.response.action = a.response;
  e.response.k = a.k;
  e.response.t = a.t;
  e.response.apply_step = m.response_apply_step();
  e.response.applied = a.applied;
  e.response.time_scale = m.response_time_scale();
  e.response.provisional = m.response_provisional();
  return first(step(m.response_apply_step()), finite(m.response_time_scale(), "response_time_scale"));
}

}  // namespace rfdi::dds

namespace rfdi::dds {
namespace {

std::string fault_fields(unsigned type, double onset_s, double slope, double tau_max) {
  if (type > msg::SATURATED_FAULT) return "fault type " + std::to_string(type) + " unknown";
  std::string why = first(finite(onset_s, "onset_s"), finite(slope, "slope"), finite(tau_max, "tau_max"));
  if (why.empty() && type == msg::SATURATED_FAULT && tau_max < 0) why = "tau_max is negative";
  return why;
}

}  // namespace

void to_msg(const FaultSpec& f, uint64_t id, const std::string& who, msg::FaultInjection& m) {
  m.id(id);
  m.joint(static_cast<uint16_t>(f.joint + 1));
  m.type(static_cast<msg::FaultType>(f.type));
  m.onset_s(f.onset_s);
  m.slope(f.slope);
  m.tau_max(f.tau_max);
  m.who(who.substr(0, 63));
}

std::string from_msg(const msg::FaultInjection& m, int n, FaultSpec& f) {
  std::string why = first(joint_in(m.joint(), n, false, f.joint),
                          fault_fields(m.type(), m.onset_s(), m.slope(), m.tau_max()));
  if (!why.empty()) return why;
  f.type = static_cast<FaultType>(m.type());
  f.onset_s = m.onset_s();
  f.slope = m.slope();
  f.tau_max = m.tau_max();
  return "";
}

void to_msg(const InjectionOutcome& o, msg::InjectionResult& m) {
  m.id(o.id);
  m.applied(o.applied);
  m.joint(static_cast<uint16_t>(o.fault.joint + 1));
  m.type(static_cast<msg::FaultType>(o.fault.type));
  m.onset_s(o.fault.onset_s);
  m.onset_step(o.onset_step);
  m.slope(o.fault.slope);
  m.tau_max(o.fault.tau_max);
  m.reason(o.reason.substr(0, 127));
}

std::string from_msg(const msg::InjectionResult& m, int n, InjectionOutcome& o) {
  o.id = m.id();
  o.applied = m.applied();
  o.reason = m.reason().to_string();
  if (!o.applied) return "";  // a refusal names what was wrong; its fields need not be valid
  std::string why = first(joint_in(m.joint(), n, false, o.fault.joint),
                          fault_fields(m.type(), m.onset_s(), m.slope(), m.tau_max()), step(m.onset_step()));
  if (!why.empty()) return why;
  o.fault.type = static_cast<FaultType>(m.type());
  o.fault.onset_s = m.onset_s();
  o.fault.slope = m.slope();
  o.fault.tau_max = m.tau_max();
  o.onset_step = m.onset_step();
  return "";
}

}  // namespace rfdi::dds
