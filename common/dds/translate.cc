#include "common/dds/translate.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/dds/names.h"

namespace rfdi::dds {

// --- enums: explicit tables both ways (the switches cover every enumerator: -Wswitch) ----------

msg::ControlMode to_wire(ControlMode v) {
  switch (v) {
    case ControlMode::kTracking: return msg::TRACKING;
    case ControlMode::kDerated: return msg::DERATED;
    case ControlMode::kStopping: return msg::STOPPING;
    case ControlMode::kHolding: return msg::HOLDING;
  }
  throw std::logic_error("not a ControlMode: " + std::to_string(static_cast<int>(v)));
}
bool from_wire(msg::ControlMode v, ControlMode& out) {
  switch (v) {
    case msg::TRACKING: out = ControlMode::kTracking; return true;
    case msg::DERATED: out = ControlMode::kDerated; return true;
    case msg::STOPPING: out = ControlMode::kStopping; return true;
    case msg::HOLDING: out = ControlMode::kHolding; return true;
  }
  return false;
}

msg::JointAction to_wire(JointAction v) {
  switch (v) {
    case JointAction::kTrack: return msg::TRACK;
    case JointAction::kCut: return msg::CUT;
    case JointAction::kBrake: return msg::BRAKE;
    case JointAction::kCutBrake: return msg::CUT_BRAKE;
    case JointAction::kProbe: return msg::PROBE;
  }
  throw std::logic_error("not a JointAction: " + std::to_string(static_cast<int>(v)));
}
// A JointAction sent as a number (TorqueCommand.actions, AccommodationCommand.joint).
static bool action_from_number(uint32_t v, JointAction& out) {
  for (msg::JointAction w : {msg::TRACK, msg::CUT, msg::BRAKE, msg::CUT_BRAKE, msg::PROBE}) {
    if (v == static_cast<uint32_t>(w)) return from_wire(w, out);
  }
  return false;
}
bool from_wire(msg::JointAction v, JointAction& out) {
  switch (v) {
    case msg::TRACK: out = JointAction::kTrack; return true;
    case msg::CUT: out = JointAction::kCut; return true;
    case msg::BRAKE: out = JointAction::kBrake; return true;
    case msg::CUT_BRAKE: out = JointAction::kCutBrake; return true;
    case msg::PROBE: out = JointAction::kProbe; return true;
  }
  return false;
}

msg::FaultClass to_wire(FaultClass v) {
  switch (v) {
    case FaultClass::kNone: return msg::NO_FAULT;
    case FaultClass::kFreeSwinging: return msg::FREE_SWINGING;
    case FaultClass::kLocked: return msg::LOCKED;
    case FaultClass::kRamp: return msg::RAMP;
    case FaultClass::kSaturated: return msg::SATURATED;
    case FaultClass::kUnknown: return msg::UNKNOWN;
    case FaultClass::kUndetermined: return msg::UNDETERMINED;
  }
  throw std::logic_error("not a FaultClass: " + std::to_string(static_cast<int>(v)));
}
bool from_wire(msg::FaultClass v, FaultClass& out) {
  switch (v) {
    case msg::NO_FAULT: out = FaultClass::kNone; return true;
    case msg::FREE_SWINGING: out = FaultClass::kFreeSwinging; return true;
    case msg::LOCKED: out = FaultClass::kLocked; return true;
    case msg::RAMP: out = FaultClass::kRamp; return true;
    case msg::SATURATED: out = FaultClass::kSaturated; return true;
    case msg::UNKNOWN: out = FaultClass::kUnknown; return true;
    case msg::UNDETERMINED: out = FaultClass::kUndetermined; return true;
  }
  return false;
}

msg::FaultType to_wire(FaultType v) {
  switch (v) {
    case FaultType::kFreeSwinging: return msg::FREE_SWINGING_FAULT;
    case FaultType::kLocked: return msg::LOCKED_FAULT;
    case FaultType::kRamp: return msg::RAMP_FAULT;
    case FaultType::kSaturated: return msg::SATURATED_FAULT;
  }
  throw std::logic_error("not a FaultType: " + std::to_string(static_cast<int>(v)));
}
bool from_wire(msg::FaultType v, FaultType& out) {
  switch (v) {
    case msg::FREE_SWINGING_FAULT: out = FaultType::kFreeSwinging; return true;
    case msg::LOCKED_FAULT: out = FaultType::kLocked; return true;
    case msg::RAMP_FAULT: out = FaultType::kRamp; return true;
    case msg::SATURATED_FAULT: out = FaultType::kSaturated; return true;
  }
  return false;
}

msg::Severity to_wire(Severity v) {
  switch (v) {
    case Severity::kInfo: return msg::INFO;
    case Severity::kWarning: return msg::WARNING;
    case Severity::kCritical: return msg::CRITICAL;
  }
  throw std::logic_error("not a Severity: " + std::to_string(static_cast<int>(v)));
}
bool from_wire(msg::Severity v, Severity& out) {
  switch (v) {
    case msg::INFO: out = Severity::kInfo; return true;
    case msg::WARNING: out = Severity::kWarning; return true;
    case msg::CRITICAL: out = Severity::kCritical; return true;
  }
  return false;
}

msg::ResponseAction to_wire(Action v) {
  switch (v) {
    case Action::kNone: return msg::NO_ACTION;
    case Action::kBrakeHold: return msg::BRAKE_HOLD;
    case Action::kCutBrakeStop: return msg::CUT_BRAKE_STOP;
    case Action::kDerate: return msg::DERATE;
    case Action::kContinueHealthy: return msg::CONTINUE_HEALTHY;
    case Action::kControlledStop: return msg::CONTROLLED_STOP;
    case Action::kSafeStop: return msg::SAFE_STOP;
    case Action::kReleaseWatch: return msg::RELEASE_WATCH;
    case Action::kReleaseProbe: return msg::RELEASE_PROBE;
  }
  throw std::logic_error("not a Action: " + std::to_string(static_cast<int>(v)));
}
bool from_wire(msg::ResponseAction v, Action& out) {
  switch (v) {
    case msg::NO_ACTION: out = Action::kNone; return true;
    case msg::BRAKE_HOLD: out = Action::kBrakeHold; return true;
    case msg::CUT_BRAKE_STOP: out = Action::kCutBrakeStop; return true;
    case msg::DERATE: out = Action::kDerate; return true;
    case msg::CONTINUE_HEALTHY: out = Action::kContinueHealthy; return true;
    case msg::CONTROLLED_STOP: out = Action::kControlledStop; return true;
    case msg::SAFE_STOP: out = Action::kSafeStop; return true;
    case msg::RELEASE_WATCH: out = Action::kReleaseWatch; return true;
    case msg::RELEASE_PROBE: out = Action::kReleaseProbe; return true;
  }
  return false;
}

msg::IdentifierMethod to_wire(IdentifierMethod v) {
  switch (v) {
    case IdentifierMethod::kSeedObserver: return msg::SEED_OBSERVER;
    case IdentifierMethod::kMomentumObserver: return msg::MOMENTUM_OBSERVER;
  }
  throw std::logic_error("not a IdentifierMethod: " + std::to_string(static_cast<int>(v)));
}
bool from_wire(msg::IdentifierMethod v, IdentifierMethod& out) {
  switch (v) {
    case msg::SEED_OBSERVER: out = IdentifierMethod::kSeedObserver; return true;
    case msg::MOMENTUM_OBSERVER: out = IdentifierMethod::kMomentumObserver; return true;
  }
  return false;
}

bool known(msg::ServiceState v) {
  switch (v) {
    case msg::STARTING:
    case msg::READY:
    case msg::RUNNING:
    case msg::FINISHED:
    case msg::SHUTTING_DOWN:
    case msg::FAILED: return true;
  }
  return false;
}

// --- strings ---------------------------------------------------------------------------------

bool valid_utf8(std::string_view s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const size_t size = s.size();
  size_t i = 0;
  while (i < size) {
    const unsigned c = p[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    // The length of the sequence and the range of its second byte (RFC 3629, section 4): that
    // range is what excludes overlong forms, surrogates and code points above U+10FFFF.
    size_t len = 0;
    unsigned lo = 0x80, hi = 0xBF;
    if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      if (c == 0xE0) lo = 0xA0;
      if (c == 0xED) hi = 0x9F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      if (c == 0xF0) lo = 0x90;
      if (c == 0xF4) hi = 0x8F;
    } else {
      return false;  // a continuation byte first, C0/C1 (overlong) or F5..FF
    }
    if (size - i < len) return false;
    if (p[i + 1] < lo || p[i + 1] > hi) return false;
    for (size_t j = 2; j < len; ++j) {
      if (p[i + j] < 0x80 || p[i + j] > 0xBF) return false;
    }
    i += len;
  }
  return true;
}

std::string fit(const std::string& s, size_t max) {
  if (s.size() <= max) return s;
  size_t end = max;
  // Back over continuation bytes to the start of the character cut in two.
  while (end > 0 && (static_cast<unsigned char>(s[end]) & 0xC0) == 0x80) --end;
  return s.substr(0, end);
}

namespace {

void put(const Vec& v, std::vector<double>& out) {
  out.resize(static_cast<size_t>(v.size()));
  for (int i = 0; i < v.size(); ++i) out[i] = v[i];
}
void put(const JointMask& b, int n, std::vector<bool>& out) {
  out.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) out[i] = b[i];
}

// The bounds themselves: a joint count the core's vectors can hold, a step count.
std::string bounds(const WireBounds& b) {
  if (b.n < 1 || b.n > kMaxJoints) {
    return "bounds: " + std::to_string(b.n) + " joints, expected 1.." + std::to_string(kMaxJoints);
  }
  if (b.steps < 0) return "bounds: " + std::to_string(b.steps) + " steps";
  return {};
}

// Reads a joint vector; the reason it is wrong, or "".
std::string get(const std::vector<double>& in, int n, const char* field, Vec& out) {
  if (in.size() != static_cast<size_t>(n)) {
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
  if (in.size() != static_cast<size_t>(n)) {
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
// v in [lo, hi] (and so finite).
std::string within(double v, double lo, double hi, const char* field) {
  if (std::isfinite(v) && v >= lo && v <= hi) return {};
  return std::string(field) + " " + std::to_string(v) + " outside [" + std::to_string(lo) + ", " +
         std::to_string(hi) + "]";
}
// A step of the run: 0 <= k < steps.
std::string step(int64_t k, const WireBounds& b, const char* field) {
  if (k >= 0 && k < b.steps) return {};
  if (b.steps == kAnySteps && k < 0) return std::string(field) + ": step " + std::to_string(k) + " is negative";
  return std::string(field) + ": step " + std::to_string(k) + " outside the run's steps 0.." +
         std::to_string(b.steps - 1);
}
// A step `later` in force from `decided` on: decided <= later <= decided + kMaxLatencySteps.
// Any two int64 (decided may not have been checked yet: first() evaluates every check): their
// difference, later >= decided, is taken in uint64, where it cannot overflow.
std::string latency(int64_t decided, int64_t later, const char* field) {
  if (later >= decided &&
      static_cast<uint64_t>(later) - static_cast<uint64_t>(decided) <= static_cast<uint64_t>(kMaxLatencySteps)) {
    return {};
  }
  return std::string(field) + " " + std::to_string(later) + " not within " +
         std::to_string(kMaxLatencySteps) + " steps after step " + std::to_string(decided);
}
// A string of the wire: valid UTF-8, at most `max` bytes (the IDL's bound).
std::string text(std::string_view s, size_t max, const char* field) {
  if (s.size() > max) {
    return std::string(field) + ": " + std::to_string(s.size()) + " bytes, at most " + std::to_string(max);
  }
  if (!valid_utf8(s)) return std::string(field) + " is not valid UTF-8";
  return {};
}
template <size_t N>
std::string_view view(const eprosima::fastrtps::fixed_string<N>& s) {
  return {s.c_str(), s.size()};
}
// Chains checks: the first failure wins.
template <typename... R>
std::string first(const R&... r) {
  std::string out;
  ((out.empty() && !r.empty() ? (void)(out = r) : (void)0), ...);
  return out;
}
// A 1-based joint on the wire (0 allowed when `arm` says so) to 0-based (-1: the arm).
std::string joint_in(unsigned joint, int n, bool arm, int& out, const char* field = "joint") {
  if ((joint == 0 && arm) || (joint >= 1 && static_cast<int>(joint) <= n)) {
    out = static_cast<int>(joint) - 1;
    return {};
  }
  return std::string(field) + " " + std::to_string(joint) + " outside " + (arm ? "0.." : "1..") +
         std::to_string(n);
}
uint16_t joint_out(int j) { return static_cast<uint16_t>(j < 0 ? 0 : j + 1); }

std::string unknown(const char* field, uint32_t v) {
  return std::string(field) + " " + std::to_string(v) + " unknown";
}
template <typename W>
uint32_t number(W v) {
  return static_cast<uint32_t>(v);  // for a reason's text only
}

// The service whose alerts have ids in `id`'s range, or nullptr: supervisor 1..kMaxEvents,
// controller and plant from their bases (compared before any addition: ids are 64-bit).
const char* alert_owner(uint64_t id) {
  auto in = [id](uint64_t base) { return id > base && id - base <= kMaxEvents; };
  if (in(0)) return service::kSupervisor;
  if (in(kControllerAlertBase)) return service::kController;
  if (in(kPlantAlertBase)) return service::kPlant;
  return nullptr;
}
std::string alert_id(uint64_t id, const char* field) {
  if (alert_owner(id) != nullptr) return {};
  return std::string(field) + " " + std::to_string(id) + " outside the alert id ranges (1.." +
         std::to_string(kMaxEvents) + " and the same above " + std::to_string(kControllerAlertBase) +
         " and " + std::to_string(kPlantAlertBase) + ")";
}

std::string fault_fields(msg::FaultType type, double onset_s, double slope, double tau_max,
                         FaultType& out) {
  if (!from_wire(type, out)) return unknown("type", number(type));
  std::string why = first(finite(onset_s, "onset_s"), finite(slope, "slope"), finite(tau_max, "tau_max"));
  if (why.empty() && out == FaultType::kSaturated && tau_max < 0) why = "tau_max is negative";
  return why;
}

}  // namespace

// --- rfdi/plant/state ------------------------------------------------------------------------

void to_msg(const JointSample& s, msg::JointState& m) {
  const int n = static_cast<int>(s.q.size());
  m.k(s.k);
  m.t(s.t);
  put(s.q, m.q());
  put(s.dq, m.dq());
  put(s.tau_applied, m.tau_applied());
  put(s.braked, n, m.braked());
}

std::string from_msg(const msg::JointState& m, const WireBounds& b, JointSample& s) {
  if (std::string why = bounds(b); !why.empty()) return why;
  const int n = b.n;
  s.k = m.k();
  s.t = m.t();
  return first(step(m.k(), b, "k"), finite(m.t(), "t"), get(m.q(), n, "q", s.q),
               get(m.dq(), n, "dq", s.dq), get(m.tau_applied(), n, "tau_applied", s.tau_applied),
               get(m.braked(), n, "braked", s.braked));
}

// --- rfdi/plant/truth ------------------------------------------------------------------------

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

std::string from_msg(const msg::PlantTruth& m, const WireBounds& b, PlantTruth& s) {
  if (std::string why = bounds(b); !why.empty()) return why;
  const int n = b.n;
  s.k = m.k();
  s.t = m.t();
  return first(step(m.k(), b, "k"), finite(m.t(), "t"), get(m.q(), n, "q", s.q),
               get(m.dq(), n, "dq", s.dq), get(m.ddq(), n, "ddq", s.ddq),
               get(m.zeta(), n, "zeta", s.zeta), get(m.zeta_bar(), n, "zeta_bar", s.zeta_bar),
               get(m.brake_torque(), n, "brake_torque", s.brake_torque),
               get(m.fault_active(), n, "fault_active", s.fault_active),
               get(m.held(), n, "held", s.held));
}

// --- rfdi/control/torque ---------------------------------------------------------------------

void to_msg(const TorqueStep& s, msg::TorqueCommand& m) {
  const int n = static_cast<int>(s.cmd.tau.size());
  m.k(s.cmd.k);
  put(s.cmd.tau, m.tau());
  put(s.cmd.brake, n, m.brake());
  put(s.cmd.power_off, n, m.power_off());
  m.mode(to_wire(s.cmd.mode));
  m.time_scale(s.cmd.time_scale);
  put(s.q_ref, m.q_ref());
  m.actions().resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) m.actions()[i] = static_cast<uint32_t>(to_wire(s.in_force.joint[i]));
  m.stop(s.in_force.stop);
}

std::string from_msg(const msg::TorqueCommand& m, const WireBounds& b, TorqueStep& s) {
  if (std::string why = bounds(b); !why.empty()) return why;
  const int n = b.n;
  s.cmd.k = m.k();
  // The time scale in force: 0 once a stop has brought the trajectory to rest.
  std::string why =
      first(step(m.k(), b, "k"), get(m.tau(), n, "tau", s.cmd.tau),
            get(m.brake(), n, "brake", s.cmd.brake),
            get(m.power_off(), n, "power_off", s.cmd.power_off),
            within(m.time_scale(), 0.0, 1.0, "time_scale"), get(m.q_ref(), n, "q_ref", s.q_ref));
  if (!why.empty()) return why;
  if (!from_wire(m.mode(), s.cmd.mode)) return unknown("mode", number(m.mode()));
  s.cmd.time_scale = m.time_scale();
  if (m.actions().size() != static_cast<size_t>(n)) {
    return "actions: " + std::to_string(m.actions().size()) + " values, expected " + std::to_string(n);
  }
  s.in_force = AccommodationCommand{};
  for (int i = 0; i < n; ++i) {
    if (!action_from_number(m.actions()[i], s.in_force.joint[i])) {
      return unknown(("actions[" + std::to_string(i + 1) + "]").c_str(), m.actions()[i]);
    }
  }
  s.in_force.stop = m.stop();
  s.in_force.time_scale = m.time_scale();
  return {};
}

// --- rfdi/detector/residual ------------------------------------------------------------------

void to_msg(const DetectorResult& r, const Vec& mu, msg::Residual& m) {
  const int n = static_cast<int>(r.eps.size());
  m.k(r.k);
  put(r.eps, m.eps());
  put(r.dead_zone, m.dead_zone());
  put(mu, m.mu());
  put(r.detected, n, m.detected());
  put(r.new_detection, n, m.new_detection());
}

std::string from_msg(const msg::Residual& m, const WireBounds& b, DetectorResult& r) {
  if (std::string why = bounds(b); !why.empty()) return why;
  const int n = b.n;
  r.k = m.k();
  Vec mu;
  return first(step(m.k(), b, "k"), get(m.eps(), n, "eps", r.eps),
               get(m.dead_zone(), n, "dead_zone", r.dead_zone), get(m.mu(), n, "mu", mu),
               get(m.detected(), n, "detected", r.detected),
               get(m.new_detection(), n, "new_detection", r.new_detection));
}

// --- rfdi/detector/detection -----------------------------------------------------------------

void to_msg(const DetectionEvent& e, msg::FaultDetection& m) {
  m.joint(joint_out(e.joint));
  m.k(e.k);
  m.t(e.t);
  m.dead_zone(e.dead_zone);
  m.mu(e.mu);
}

std::string from_msg(const msg::FaultDetection& m, const WireBounds& b, DetectionEvent& e) {
  if (std::string why = bounds(b); !why.empty()) return why;
  std::string why = first(joint_in(m.joint(), b.n, false, e.joint), step(m.k(), b, "k"),
                          finite(m.t(), "t"), finite(m.dead_zone(), "dead_zone"),
                          finite(m.mu(), "mu"));
  if (!why.empty()) return why;
  e.k = m.k();
  e.t = m.t();
  e.dead_zone = m.dead_zone();
  e.mu = m.mu();
  return {};
}

// --- rfdi/identifier/signature ---------------------------------------------------------------

void to_msg(const Signature& s, IdentifierMethod method, msg::FaultSignature& m) {
  m.k(s.k);
  m.active(s.active);
  m.method(to_wire(method));
  put(s.zeta_hat, m.zeta_hat());
  put(s.zeta_tau, m.zeta_tau());
  put(s.e, m.e());
}

std::string from_msg(const msg::FaultSignature& m, const WireBounds& b, Signature& s,
                     IdentifierMethod& method) {
  if (std::string why = bounds(b); !why.empty()) return why;
  const int n = b.n;
  s.k = m.k();
  s.active = m.active();
  if (!from_wire(m.method(), method)) return unknown("method", number(m.method()));
  return first(step(m.k(), b, "k"), get(m.zeta_hat(), n, "zeta_hat", s.zeta_hat),
               get(m.zeta_tau(), n, "zeta_tau", s.zeta_tau), get(m.e(), n, "e", s.e));
}

// --- rfdi/supervisor/diagnosis ---------------------------------------------------------------

void to_msg(const Diagnosis& d, uint32_t index, msg::FaultDiagnosis& m) {
  m.index(index);
  m.joint(joint_out(d.joint));
  m.cls(to_wire(d.cls));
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
  m.creep(f.creep);
  m.candidates().assign(f.candidates.begin(), f.candidates.end());
  m.committed(d.committed());
}

std::string from_msg(const msg::FaultDiagnosis& m, const WireBounds& b, Diagnosis& d) {
  if (std::string why = bounds(b); !why.empty()) return why;
  if (m.index() >= kMaxEvents) {
    return "index " + std::to_string(m.index()) + " outside 0.." + std::to_string(kMaxEvents - 1);
  }
  FaultClass cls;
  if (!from_wire(m.cls(), cls)) return unknown("cls", number(m.cls()));
  if (m.candidates().size() != static_cast<size_t>(kFaultClassCount)) {
    return "candidates: " + std::to_string(m.candidates().size()) + " values, expected " +
           std::to_string(kFaultClassCount);
  }
  for (size_t c = 0; c < m.candidates().size(); ++c) {
    const double x = m.candidates()[c];
    if (!std::isfinite(x) || x < 0 || x > 1) {
      return "candidates[" + std::to_string(c) + "]: probability " + std::to_string(x) +
             " outside [0, 1]";
    }
  }
  std::string why = first(joint_in(m.joint(), b.n, false, d.joint), step(m.k(), b, "k"),
                          finite(m.t(), "t"), within(m.confidence(), 0.0, 1.0, "confidence"));
  if (!why.empty()) return why;
  d.cls = cls;
  if (m.committed() != d.committed()) {
    return std::string("committed: ") + (m.committed() ? "true" : "false") + " for class " +
           std::string(fault_class_name(cls));
  }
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
  f.creep = m.creep();
  std::copy(m.candidates().begin(), m.candidates().end(), f.candidates.begin());
  // The evidence may be NaN legitimately (a fit that was not possible; the report writes it as
  // null); the class and the parameters it names may not.
  if (d.cls == FaultClass::kRamp) return first(finite(f.slope, "slope"), finite(f.ramp_start, "ramp_start"));
  if (d.cls == FaultClass::kSaturated) return finite(f.tau_max, "tau_max");
  return {};
}

// --- rfdi/supervisor/accommodation -----------------------------------------------------------

void to_msg(const AccommodationEvent& e, int n, msg::AccommodationCommand& m) {
  m.seq(e.seq);
  m.decided_step(e.decided_step);
  m.apply_step(e.cmd.apply_step);
  m.joint().resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) m.joint()[i] = static_cast<uint32_t>(to_wire(e.cmd.joint[i]));
  m.probe_torque().assign(e.cmd.probe_torque.begin(), e.cmd.probe_torque.begin() + n);
  m.time_scale(e.cmd.time_scale);
  m.stop(e.cmd.stop);
  m.reason(fit(e.reason, kMaxReason));
}

std::string from_msg(const msg::AccommodationCommand& m, const WireBounds& b, AccommodationEvent& e) {
  if (std::string why = bounds(b); !why.empty()) return why;
  const int n = b.n;
  if (m.seq() == 0 || m.seq() > kMaxEvents) {
    return "seq " + std::to_string(m.seq()) + " outside 1.." + std::to_string(kMaxEvents) +
           " (commands count from 1)";
  }
  if (m.joint().size() != static_cast<size_t>(n)) {
    return "joint: " + std::to_string(m.joint().size()) + " actions, expected " + std::to_string(n);
  }
  if (!std::isfinite(m.time_scale()) || m.time_scale() <= 0 || m.time_scale() > 1) {
    return "time_scale " + std::to_string(m.time_scale()) + " outside (0, 1]";
  }
  std::string why = first(step(m.decided_step(), b, "decided_step"),
                          latency(m.decided_step(), m.apply_step(), "apply_step"),
                          text(view(m.reason()), kMaxReason, "reason"));
  if (!why.empty()) return why;
  Vec probe;
  if (why = get(m.probe_torque(), n, "probe_torque", probe); !why.empty()) return why;
  e.cmd = AccommodationCommand{};
  for (int i = 0; i < n; ++i) {
    if (!action_from_number(m.joint()[i], e.cmd.joint[i])) {
      return unknown(("joint[" + std::to_string(i + 1) + "]").c_str(), m.joint()[i]);
    }
    if (probe[i] != 0.0 && e.cmd.joint[i] != JointAction::kProbe) {
      return "probe_torque[" + std::to_string(i + 1) + "] " + std::to_string(probe[i]) +
             " for a joint that is not probed";
    }
    e.cmd.probe_torque[i] = probe[i];
  }
  e.seq = m.seq();
  e.decided_step = m.decided_step();
  e.cmd.apply_step = m.apply_step();
  e.cmd.time_scale = m.time_scale();
  e.cmd.stop = m.stop();
  e.reason = m.reason().to_string();
  return {};
}

// --- rfdi/supervisor/status ------------------------------------------------------------------

void to_msg(const SupervisorProgress& p, msg::SupervisorStatus& m) {
  m.k(p.k);
  m.diagnoses(p.diagnoses);
  m.alerts(p.alerts);
  m.commands(p.commands);
}

std::string from_msg(const msg::SupervisorStatus& m, const WireBounds& b, SupervisorProgress& p) {
  if (std::string why = bounds(b); !why.empty()) return why;
  if (std::string why = step(m.k(), b, "k"); !why.empty()) return why;
  auto count = [](uint32_t v, const char* field) {
    return v <= kMaxEvents ? std::string()
                           : std::string(field) + " " + std::to_string(v) + " above " +
                                 std::to_string(kMaxEvents);
  };
  std::string why = first(count(m.diagnoses(), "diagnoses"), count(m.alerts(), "alerts"),
                          count(m.commands(), "commands"));
  if (!why.empty()) return why;
  p.k = m.k();
  p.diagnoses = m.diagnoses();
  p.alerts = m.alerts();
  p.commands = m.commands();
  return {};
}

// --- rfdi/supervisor/alert -------------------------------------------------------------------

void to_msg(const AlertEvent& e, msg::Alert& m) {
  const Alert& a = e.alert;
  m.id(a.id);
  m.severity(to_wire(a.severity));
  m.joint(joint_out(a.joint));
  m.cls(to_wire(a.cls));
  m.k(a.k);
  m.t(a.t);
  m.text(fit(a.text, kMaxText));
  m.response(to_wire(a.response));
  m.applied(a.applied);
  m.acknowledged(a.acknowledged);
  m.acknowledged_by(fit(e.acknowledged_by, kMaxWho));
  m.source(fit(e.source, kMaxSource));
  m.response_index(a.response_index);
  m.response_joint(joint_out(e.response.joint));
  m.response_apply_step(e.response.apply_step);
  m.response_time_scale(e.response.time_scale);
  m.response_provisional(e.response.provisional);
}

std::string from_msg(const msg::Alert& m, const WireBounds& b, AlertEvent& e) {
  if (std::string why = bounds(b); !why.empty()) return why;
  Alert& a = e.alert;
  if (std::string why = alert_id(m.id(), "id"); !why.empty()) return why;
  std::string why = first(text(view(m.text()), kMaxText, "text"),
                          text(view(m.acknowledged_by()), kMaxWho, "acknowledged_by"),
                          text(view(m.source()), kMaxSource, "source"));
  if (!why.empty()) return why;
  const std::string_view owner = alert_owner(m.id());
  if (view(m.source()) != owner) {
    return "source \"" + m.source().to_string() + "\": id " + std::to_string(m.id()) +
           " is in the " + std::string(owner) + "'s range";
  }
  if (!from_wire(m.severity(), a.severity)) return unknown("severity", number(m.severity()));
  if (!from_wire(m.cls(), a.cls)) return unknown("cls", number(m.cls()));
  if (!from_wire(m.response(), a.response)) return unknown("response", number(m.response()));
  why = first(joint_in(m.joint(), b.n, true, a.joint), step(m.k(), b, "k"), finite(m.t(), "t"));
  if (!why.empty()) return why;
  // Any negative index means none (the IDL); a record is at most the kMaxEvents-th.
  if (m.response_index() >= 0 && static_cast<uint32_t>(m.response_index()) >= kMaxEvents) {
    return "response_index " + std::to_string(m.response_index()) + " outside 0.." +
           std::to_string(kMaxEvents - 1);
  }
  a.id = m.id();
  a.k = m.k();
  a.t = m.t();
  a.text = m.text().to_string();
  a.applied = m.applied();
  a.acknowledged = m.acknowledged();
  a.response_index = m.response_index() < 0 ? -1 : m.response_index();
  e.acknowledged_by = m.acknowledged_by().to_string();
  e.source = m.source().to_string();
  e.response = Response{};
  if (a.response_index < 0) return {};
  why = first(joint_in(m.response_joint(), b.n, true, e.response.joint, "response_joint"),
              latency(m.k(), m.response_apply_step(), "response_apply_step"));
  if (!why.empty()) return why;
  if (!std::isfinite(m.response_time_scale()) || m.response_time_scale() <= 0 ||
      m.response_time_scale() > 1) {
    return "response_time_scale " + std::to_string(m.response_time_scale()) + " outside (0, 1]";
  }
  e.response.action = a.response;
  e.response.k = a.k;
  e.response.t = a.t;
  e.response.apply_step = m.response_apply_step();
  e.response.applied = a.applied;
  e.response.time_scale = m.response_time_scale();
  e.response.provisional = m.response_provisional();
  return {};
}

// --- rfdi/operator/ack -----------------------------------------------------------------------

void to_msg(const AckEvent& e, msg::AlertAck& m) {
  m.id(e.id);
  m.who(fit(e.who, kMaxWho));
}

std::string from_msg(const msg::AlertAck& m, const WireBounds& b, AckEvent& e) {
  if (std::string why = bounds(b); !why.empty()) return why;
  std::string why = first(alert_id(m.id(), "id"), text(view(m.who()), kMaxWho, "who"));
  if (!why.empty()) return why;
  e.id = m.id();
  e.who = m.who().to_string();
  return {};
}

// --- rfdi/plant/inject, rfdi/plant/injected --------------------------------------------------

void to_msg(const FaultSpec& f, uint64_t id, const std::string& who, msg::FaultInjection& m) {
  m.id(id);
  m.joint(joint_out(f.joint));
  m.type(to_wire(f.type));
  m.onset_s(f.onset_s);
  m.slope(f.slope);
  m.tau_max(f.tau_max);
  m.who(fit(who, kMaxWho));
}

std::string from_msg(const msg::FaultInjection& m, const WireBounds& b, FaultSpec& f) {
  if (std::string why = bounds(b); !why.empty()) return why;
  FaultType type;
  std::string why = first(joint_in(m.joint(), b.n, false, f.joint),
                          fault_fields(m.type(), m.onset_s(), m.slope(), m.tau_max(), type),
                          text(view(m.who()), kMaxWho, "who"));
  if (!why.empty()) return why;
  f.type = type;
  f.onset_s = m.onset_s();
  f.slope = m.slope();
  f.tau_max = m.tau_max();
  return {};
}

void to_msg(const InjectionOutcome& o, msg::InjectionResult& m) {
  m.id(o.id);
  m.applied(o.applied);
  m.joint(joint_out(o.fault.joint));
  m.type(to_wire(o.fault.type));
  m.onset_s(o.fault.onset_s);
  m.onset_step(o.onset_step);
  m.slope(o.fault.slope);
  m.tau_max(o.fault.tau_max);
  m.reason(fit(o.reason, kMaxInjectionReason));
}

std::string from_msg(const msg::InjectionResult& m, const WireBounds& b, InjectionOutcome& o) {
  if (std::string why = bounds(b); !why.empty()) return why;
  if (std::string why = text(view(m.reason()), kMaxInjectionReason, "reason"); !why.empty()) {
    return why;
  }
  o.id = m.id();
  o.applied = m.applied();
  o.reason = m.reason().to_string();
  if (!o.applied) return {};  // a refusal names what was wrong; its fields need not be valid
  FaultType type;
  std::string why = first(joint_in(m.joint(), b.n, false, o.fault.joint),
                          fault_fields(m.type(), m.onset_s(), m.slope(), m.tau_max(), type),
                          step(m.onset_step(), b, "onset_step"));
  if (!why.empty()) return why;
  o.fault.type = type;
  o.fault.onset_s = m.onset_s();
  o.fault.slope = m.slope();
  o.fault.tau_max = m.tau_max();
  o.onset_step = m.onset_step();
  return {};
}

// --- rfdi/health -----------------------------------------------------------------------------

std::string check(const msg::Heartbeat& m, const WireBounds& b) {
  if (b.steps < 0) return "bounds: " + std::to_string(b.steps) + " steps";
  std::string why = first(text(view(m.name()), kMaxServiceName, "name"),
                          text(view(m.host()), kMaxHost, "host"),
                          text(view(m.detail()), kMaxDetail, "detail"));
  if (!why.empty()) return why;
  const std::string_view name = view(m.name());
  if (std::none_of(service::kAll.begin(), service::kAll.end(),
                   [&](const char* s) { return name == s; })) {
    return "name \"" + std::string(name) + "\" is not a service";
  }
  // kill(2) reads a pid_t: a larger number would name a process group.
  if (m.pid() == 0 || m.pid() > static_cast<uint32_t>(std::numeric_limits<int32_t>::max())) {
    return "pid " + std::to_string(m.pid()) + " outside 1.." +
           std::to_string(std::numeric_limits<int32_t>::max());
  }
  if (!known(m.state())) return unknown("state", number(m.state()));
  if (m.last_step() < -1 || m.last_step() > b.steps) {
    return "last_step " + std::to_string(m.last_step()) + " outside -1.." + std::to_string(b.steps);
  }
  if (m.steps() > static_cast<uint64_t>(b.steps)) {
    return "steps " + std::to_string(m.steps()) + " above the run's " + std::to_string(b.steps);
  }
  auto period = [](double v, const char* field) {
    return std::isfinite(v) && v >= 0 ? std::string()
                                      : std::string(field) + " " + std::to_string(v) +
                                            " is not a finite duration >= 0";
  };
  return first(period(m.period_p50_us(), "period_p50_us"), period(m.period_p99_us(), "period_p99_us"),
               period(m.period_max_us(), "period_max_us"), period(m.cpu_s(), "cpu_s"));
}

// --- transitional ----------------------------------------------------------------------------

std::string from_msg(const msg::JointState& m, int n, JointSample& s) {
  return from_msg(m, WireBounds{n, kAnySteps}, s);
}
std::string from_msg(const msg::PlantTruth& m, int n, PlantTruth& s) {
  return from_msg(m, WireBounds{n, kAnySteps}, s);
}
std::string from_msg(const msg::FaultInjection& m, int n, FaultSpec& f) {
  return from_msg(m, WireBounds{n, kAnySteps}, f);
}
std::string from_msg(const msg::InjectionResult& m, int n, InjectionOutcome& o) {
  return from_msg(m, WireBounds{n, kAnySteps}, o);
}
std::string from_msg(const msg::TorqueCommand& m, int n, TorqueStep& s) {
  return from_msg(m, WireBounds{n, kAnySteps}, s);
}
std::string from_msg(const msg::Residual& m, int n, DetectorResult& r) {
  return from_msg(m, WireBounds{n, kAnySteps}, r);
}
std::string from_msg(const msg::FaultSignature& m, int n, Signature& s, IdentifierMethod& method) {
  return from_msg(m, WireBounds{n, kAnySteps}, s, method);
}
std::string from_msg(const msg::FaultDiagnosis& m, int n, Diagnosis& d) {
  return from_msg(m, WireBounds{n, kAnySteps}, d);
}
std::string from_msg(const msg::AccommodationCommand& m, int n, AccommodationEvent& e) {
  return from_msg(m, WireBounds{n, kAnySteps}, e);
}
std::string from_msg(const msg::Alert& m, int n, AlertEvent& e) {
  return from_msg(m, WireBounds{n, kAnySteps}, e);
}

}  // namespace rfdi::dds
