#include "common/supervise/supervisor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/rules/command_schedule.h"

namespace rfdi {

std::string_view action_name(Action a) {
  switch (a) {
    case Action::kNone: return "none";
    case Action::kBrakeHold: return "brake_hold";
    case Action::kCutBrakeStop: return "cut_brake_stop";
    case Action::kDerate: return "derate";
    case Action::kContinueHealthy: return "continue_healthy";
    case Action::kControlledStop: return "controlled_stop";
    case Action::kSafeStop: return "safe_stop";
    case Action::kReleaseWatch: return "release_watch";
    case Action::kReleaseProbe: return "release_probe";
  }
  return "?";
}

std::string_view severity_name(Severity s) {
  switch (s) {
    case Severity::kInfo: return "info";
    case Severity::kWarning: return "warning";
    case Severity::kCritical: return "critical";
  }
  return "?";
}

namespace {
template <typename... Args>
std::string format(const char* fmt, Args... args) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}
bool param_changed(double now, double before) {
  return std::abs(now - before) > 0.005 * std::max(std::abs(before), 1e-9);
}
}  // namespace

Supervisor::Supervisor(const RobotModel& model, SupervisorParams params)
    : model_(model),
      p_(params),
      n_(model.dof()),
      classifier_(model.dof(), p_.classifier),
      current_(n_),
      pending_(n_, FaultClass::kNone),
      pending_count_(n_, 0),
      frozen_(n_, false),
      first_eval_k_(n_, -1),
      provisional_taken_(n_, false),
      candidate_set_(n_, 0),
      phase_(n_, WatchPhase::kOff),
      q_released_(n_, 0.0),
      until_k_(n_, -1),
      last_fit_(n_) {
  for (int i = 0; i < n_; ++i) current_[i].joint = i;
  diagnoses_.reserve(64);
  responses_.reserve(16);
  alerts_.reserve(64);
}

void Supervisor::raise(Severity sev, int joint, FaultClass cls, int64_t k, double t,
                       std::string text, Action response, bool applied) {
  Alert a;
  a.id = next_alert_id_++;
  a.severity = sev;
  a.joint = joint;
  a.cls = cls;
  a.k = k;
  a.t = t;
  a.text = std::move(text);
  a.response = response;
  a.applied = applied;
  alerts_.push_back(std::move(a));
  ++out_.new_alerts;
}

bool Supervisor::acknowledge(uint64_t id) {
  for (auto& a : alerts_) {
    if (a.id == id) {
      a.acknowledged = true;
      return true;
    }
  }
  return false;
}

// The slowest demand the trajectory makes of joint i at time scale s is bounded by
//   a s^2 + b s + c,  a = A w^2 max_q sum_j |M_ij(q)|,  b = f_d A w,  c = f_s,
// and the derate picks the largest s with that bound under 90 % of tau_max; < 0 if none.
double Supervisor::derate_scale(int joint, double tau_max) const {
  const double A = p_.amplitude, w = p_.frequency;
  double m_row = 0;
  Mat M;
  for (int g = 0; g <= 40; ++g) {
    const Vec q = Vec::Constant(n_, A * (g / 20.0 - 1.0));
    model_.mass_matrix(q, M);
    m_row = std::max(m_row, M.row(joint).cwiseAbs().sum());
  }
  const double a = A * w * w * m_row, b = model_.viscous()[joint] * A * w;
  const double room = 0.9 * tau_max - model_.coulomb()[joint];
  if (room <= 0) return -1.0;
  const double s = (-b + std::sqrt(b * b + 4 * a * room)) / (2 * a);
  return std::min(1.0, s);
}

void Supervisor::respond(int joint, FaultClass cls, const ClassFit& fit, const JointSample& s) {
  const ResponseRule rule = p_.rules[static_cast<int>(cls)];
  Action action = rule.action;
  AccommodationCommand next = cmd_;
  // A joint under a release test (probed, or released at zero command: the test's verdict is
  // this commitment) goes back to its brake unless the class's response says what it does (a
  // rule may be configured that does not).
  const bool tested = phase_[joint] != WatchPhase::kOff;
  phase_[joint] = WatchPhase::kOff;
  if (tested) next.joint[joint] = JointAction::kBrake;
  std::string why;
  switch (action) {
    case Action::kBrakeHold:
      next.joint[joint] = JointAction::kBrake;
      next.stop = true;
      break;
    case Action::kCutBrakeStop:
      next.joint[joint] = JointAction::kCutBrake;
      next.stop = true;
      break;
    case Action::kDerate: {
      // (tau_max 0: found by the release probe, its clamp not measured.)
      const double scale = fit.tau_max > 0 ? derate_scale(joint, fit.tau_max) : -1.0;
      if (scale < p_.min_time_scale) {
        action = Action::kControlledStop;
        next.stop = true;
        why = fit.tau_max > 0 ? format("; no time scale >= %.2f keeps joint %d under tau_max %.3f N*m",
                                       p_.min_time_scale, joint + 1, fit.tau_max)
                              : std::string("; no derate can be sized without tau_max");
      } else {
        next.time_scale = std::min(next.time_scale, scale);
        why = format("; time scale %.3f", next.time_scale);
      }
      break;
    }
    case Action::kContinueHealthy: next.joint[joint] = JointAction::kCut; break;
    case Action::kControlledStop: next.stop = true; break;
    case Action::kSafeStop: next = make_safe_stop(next, n_, next.apply_step); break;
    case Action::kNone:
    case Action::kReleaseWatch:
    case Action::kReleaseProbe: break;
  }
  const bool apply = p_.apply_responses && action != Action::kNone;
  const bool whole_arm = action == Action::kControlledStop || action == Action::kSafeStop;
  record_response(whole_arm ? -1 : joint, action, s.k, s.t, apply, next, false);
  if (apply) {
    issue(next, s.k);
    frozen_[joint] = true;
  } else if (tested && p_.apply_responses) {
    issue(next, s.k);  // no response of its own: the brake back on
  }
  std::string params;
  // (0: not measured -- found by the release tests while the joint was held.)
  if (cls == FaultClass::kRamp) {
    params = fit.slope != 0 ? format(", slope %.4f N*m/s", fit.slope) : ", slope not measured";
  }
  if (cls == FaultClass::kSaturated) {
    params = fit.tau_max > 0 ? format(", tau_max %.3f N*m", fit.tau_max) : ", tau_max not measured";
  }
  raise(rule.severity, joint, cls, s.k, s.t,
        format("joint %d: %s (confidence %.2f%s): %s %s%s", joint + 1,
               std::string(fault_class_name(cls)).c_str(), fit.confidence, params.c_str(),
               std::string(action_name(action)).c_str(), apply ? "applied" : "recommended",
               why.c_str()),
        action, apply);
  alerts_.back().response_index = static_cast<int>(responses_.size()) - 1;
}

const SupervisorStep& Supervisor::service_lost(const std::string& service, const std::string& why,
                                               int64_t k, double t) {
  out_.new_diagnoses = 0;
  out_.new_alerts = 0;
  out_.command.reset();
  if (!stops_the_arm(service)) {
    raise(Severity::kWarning, -1, FaultClass::kNone, k, t,
          service + " stopped answering (" + why + "): the run is no longer " + what_is_lost(service),
          Action::kNone, false);
    return out_;
  }
  // Whatever apply_responses says: that concerns the responses to faults, not the system's own
  // safety. With a service gone the arm is no longer watched (or no longer controlled).
  // Final: no release test runs from here on, and no later response lifts a brake (issue()).
  safe_stopped_ = true;
  std::fill(phase_.begin(), phase_.end(), WatchPhase::kOff);
  const AccommodationCommand next = make_safe_stop(cmd_, n_, k + p_.latency_steps);
  const Response& r = record_response(-1, Action::kSafeStop, k, t, true, next, false);
  issue(next, k);
  raise(Severity::kCritical, -1, FaultClass::kNone, k, t,
        service + " stopped answering (" + why + "): safe_stop applied", Action::kSafeStop, r.applied);
  alerts_.back().response_index = static_cast<int>(responses_.size()) - 1;
  return out_;
}

const SupervisorStep& Supervisor::service_recovered(const std::string& service,
                                                    const std::string& why, int64_t k, double t) {
  out_.new_diagnoses = 0;
  out_.new_alerts = 0;
  out_.command.reset();
  raise(Severity::kInfo, -1, FaultClass::kNone, k, t,
        service + " answering again (" + why + ")" +
            (stops_the_arm(service) && stop_from_ >= 0 ? "; the arm stays stopped" : ""),
        Action::kNone, false);
  return out_;
}

bool Supervisor::stops_the_arm(const std::string& service) { return service != "recorder"; }

std::string Supervisor::what_is_lost(const std::string& service) {
  return service == "recorder" ? "recorded" : "watched";
}

void Supervisor::issue(const AccommodationCommand& next, int64_t k) {
  cmd_ = next;
  for (int j = 0; j < n_; ++j) {
    // After a safe stop every joint stays braked (powered off too if a response cut it).
    if (safe_stopped_ && cmd_.joint[j] != JointAction::kCutBrake) cmd_.joint[j] = JointAction::kBrake;
    if (cmd_.joint[j] != JointAction::kProbe) cmd_.probe_torque[j] = 0.0;
  }
  if (safe_stopped_) cmd_.stop = true;
  cmd_.apply_step = k + p_.latency_steps;
  out_.command = cmd_;
  if (cmd_.stop && stop_from_ < 0) stop_from_ = cmd_.apply_step;
  for (int j = 0; j < n_; ++j) {
    if (cmd_.joint[j] == JointAction::kBrake || cmd_.joint[j] == JointAction::kCutBrake) {
      classifier_.pause(j);
    }
  }
}

std::string Supervisor::candidates_text(const ClassFit& fit) const {
  std::string out;
  for (FaultClass c : {FaultClass::kFreeSwinging, FaultClass::kLocked, FaultClass::kRamp,
                       FaultClass::kSaturated, FaultClass::kUnknown}) {
    const double pc = fit.candidates[static_cast<int>(c)];
    if (pc < p_.candidate_min_probability) continue;
    if (!out.empty()) out += ", ";
    out += format("%s %.2f", std::string(fault_class_name(c)).c_str(), pc);
  }
  return out;
}

const Response& Supervisor::record_response(int joint, Action action, int64_t k, double t,
                                           bool applied, const AccommodationCommand& next,
                                           bool provisional) {
  Response r;
  r.joint = joint;
  r.action = action;
  r.k = k;
  r.apply_step = k + p_.latency_steps;
  r.t = t;
  r.applied = applied;
  r.time_scale = next.time_scale;
  r.provisional = provisional;
  responses_.push_back(r);
  return responses_.back();
}

// At the first evaluation: the response safe for every class still possible.
void Supervisor::provisional(int joint, const ClassFit& fit, const JointSample& s) {
  provisional_taken_[joint] = true;
  auto possible = [&](FaultClass c) {
    return fit.candidates[static_cast<int>(c)] >= p_.candidate_min_probability;
  };
  if (!possible(FaultClass::kFreeSwinging) && !possible(FaultClass::kRamp) &&
      !possible(FaultClass::kUnknown)) {
    return;  // locked or saturated: observe on, the class's response once committed
  }
  AccommodationCommand next = cmd_;
  next.joint[joint] = JointAction::kBrake;
  next.stop = true;
  const Response& r =
      record_response(joint, Action::kBrakeHold, s.k, s.t, p_.apply_responses, next, true);
  if (r.applied) issue(next, s.k);
  raise(Severity::kCritical, joint, FaultClass::kUndetermined, s.k, s.t,
        format("joint %d: fault undetermined (%s): brake_hold %s until the class is known",
               joint + 1, candidates_text(fit).c_str(), r.applied ? "applied" : "recommended"),
        Action::kBrakeHold, r.applied);
  alerts_.back().response_index = static_cast<int>(responses_.size()) - 1;
}

void Supervisor::commit(int joint, FaultClass cls, const ClassFit& fit, const JointSample& s,
                        bool changed) {
  Diagnosis& cur = current_[joint];
  cur.cls = cls;
  cur.k = s.k;
  cur.t = s.t;
  cur.fit = fit;
  cur.fit.cls = cls;
  diagnoses_.push_back(cur);
  ++out_.new_diagnoses;
  pending_count_[joint] = 0;
  pending_[joint] = FaultClass::kNone;
  if (changed) respond(joint, cls, cur.fit, s);
}

void Supervisor::decide(int joint, const ClassFit& fit, const JointSample& s) {
  const int i = joint;
  Diagnosis& cur = current_[i];
  const FaultClass top = fit.cls;
  const double p_top = fit.confidence;
  if (!cur.committed()) {
    const bool strong = p_top >= p_.commit_probability;
    pending_count_[i] = strong ? (pending_[i] == top ? pending_count_[i] + 1 : 1) : 0;
    pending_[i] = strong ? top : FaultClass::kNone;
    if (pending_count_[i] >= p_.commit_after) {
      commit(i, top, fit, s, true);
      return;
    }
    if (!provisional_taken_[i]) provisional(i, fit, s);
    // An undetermined update when the candidates or the leading class change: published, no alert.
    uint32_t set = 0;
    for (int c = 0; c < kFaultClassCount; ++c) {
      if (fit.candidates[c] >= p_.candidate_min_probability) set |= 1u << c;
    }
    set |= static_cast<uint32_t>(top) << 8;
    if (set != candidate_set_[i] || cur.cls == FaultClass::kNone) {
      candidate_set_[i] = set;
      cur.cls = FaultClass::kUndetermined;
      cur.k = s.k;
      cur.t = s.t;
      cur.fit = fit;
      diagnoses_.push_back(cur);
      ++out_.new_diagnoses;
    }
    return;
  }
  if (top != cur.cls) {
    const bool strong = p_top >= p_.revise_probability;
    pending_count_[i] = strong ? (pending_[i] == top ? pending_count_[i] + 1 : 1) : 0;
    pending_[i] = strong ? top : FaultClass::kNone;
    if (pending_count_[i] >= p_.revise_after) commit(i, top, fit, s, true);
    return;
  }
  pending_count_[i] = 0;
  pending_[i] = FaultClass::kNone;
  // Same class: a refined parameter is a revision too (no new alert).
  if ((top == FaultClass::kRamp && param_changed(fit.slope, cur.fit.slope)) ||
      (top == FaultClass::kSaturated && param_changed(fit.tau_max, cur.fit.tau_max))) {
    commit(i, top, fit, s, false);
  }
}

// The step by which a ramp of ramp_min_slope, begun at the joint's detection, would have moved
// the joint released at `from_k` by watch_travel under the model's friction.
int64_t Supervisor::creep_step(int joint, int64_t from_k) const {
  const double fs = model_.coulomb()[joint], vs = p_.coulomb_smoothing, h = 0.01;
  const double t_det = classifier_.detection_time(joint);
  double t = from_k * p_.dt, travel = 0;
  for (int i = 0; i < 100000 && travel < p_.watch_travel[joint]; ++i, t += h) {
    const double tau = p_.ramp_min_slope * std::max(0.0, t - t_det);
    if (tau >= fs) break;  // it then accelerates: the remaining travel takes a moment
    travel += vs > 0 ? vs * std::atanh(tau / fs) * h : 0.0;
  }
  return static_cast<int64_t>(std::llround(t / p_.dt)) + std::llround(0.5 / p_.dt);
}

// The active tests of a braked, undetermined joint once the arm is at rest (see the header):
//   probe    commanded the probe torque. Moved the way it was pushed: braked (confirm_wait);
//            the other way: a ramp (its actuator pushes on its own); still for probe_steps:
//            released at zero command (zero).
//   confirm_wait, confirm   braked for release_after_s, then released at zero command: moved, a
//            ramp that had pushed the probe's way; still for probe_steps, saturated (its actuator
//            delivered the probe's torque and delivers nothing at zero command).
//   zero     released at zero command: moved, a ramp; still for as long as the slowest ramp of
//            interest would allow (creep_step), free-swinging.
void Supervisor::watch(int joint, const JointSample& s) {
  const WatchPhase phase = phase_[joint];
  if (phase == WatchPhase::kConfirmWait) {
    // Braked for release_after_s from when the brake took effect, and at rest.
    if (s.k >= until_k_[joint] && std::abs(s.dq[joint]) < p_.rest_speed) {
      release(joint, s, WatchPhase::kConfirm);
    }
    return;
  }
  const double moved = s.q[joint] - q_released_[joint];
  const bool still = std::abs(moved) <= p_.watch_travel[joint];
  if (still && s.k < until_k_[joint]) return;
  ClassFit fit = last_fit_[joint];
  fit.candidates.fill(0.0);
  fit.confidence = 1.0;
  // Slope and clamp are not measured while the joint is held (the window is paused): 0.
  fit.slope = fit.ramp_start = fit.tau_max = 0.0;
  FaultClass cls = FaultClass::kRamp;
  if (phase == WatchPhase::kProbe) {
    if (still) {
      release(joint, s, WatchPhase::kZero);
      return;
    }
    if (moved * cmd_.probe_torque[joint] > 0) {
      phase_[joint] = WatchPhase::kConfirmWait;
      until_k_[joint] = brake_again(joint, s) + std::llround(p_.release_after_s / p_.dt);
      raise(Severity::kInfo, joint, FaultClass::kUndetermined, s.k, s.t,
            format("joint %d: moved under the probe; braked, released at zero command in %.1f s "
                   "(a ramp moves on, a saturation does not)",
                   joint + 1, p_.release_after_s),
            Action::kBrakeHold, true);
      alerts_.back().response_index = static_cast<int>(responses_.size()) - 1;
      return;
    }
  } else if (still) {
    cls = phase == WatchPhase::kConfirm ? FaultClass::kSaturated : FaultClass::kFreeSwinging;
    // (The saturated class's response is the arm's: the joint's own brake, recorded as such.)
    if (cls == FaultClass::kSaturated) brake_again(joint, s);
  }
  fit.candidates[static_cast<int>(cls)] = 1.0;
  commit(joint, cls, fit, s, true);  // its response ends the test (respond())
}

// A tested joint braked again, recorded as a provisional brake_hold; the step it takes effect.
int64_t Supervisor::brake_again(int joint, const JointSample& s) {
  AccommodationCommand next = cmd_;
  next.joint[joint] = JointAction::kBrake;
  const Response& r = record_response(joint, Action::kBrakeHold, s.k, s.t, true, next, true);
  issue(next, s.k);
  return r.apply_step;
}

// How long a probe (and its confirmation) lasts: the time an actuator clamped at
// release_probe_min_fs f_s would need to move the joint watch_travel under the model's
// friction, plus 0.5 s.
int64_t Supervisor::probe_steps(int joint, const JointSample& s) const {
  const double fs = model_.coulomb()[joint], vs = p_.coulomb_smoothing;
  double t = 0;
  if (vs > 0) {
    t = p_.watch_travel[joint] / (vs * std::atanh(std::min(p_.release_probe_min_fs, 0.999)));
  } else {
    // With sgn friction a clamp under f_s cannot move the joint: the probe reveals those over
    // it, from midway between f_s and the probe's torque.
    const double r = std::max(p_.release_probe_min_fs, 0.5 * (1 + p_.release_probe_fs));
    Mat M;
    model_.mass_matrix(s.q, M);
    t = std::sqrt(2 * p_.watch_travel[joint] * M(joint, joint) / ((r - 1) * fs));
  }
  return static_cast<int64_t>(std::llround((t + 0.5) / p_.dt));
}

// Releases joint i into `phase`: at the probe torque (towards q = 0), or at zero command.
void Supervisor::release(int joint, const JointSample& s, WatchPhase phase) {
  AccommodationCommand next = cmd_;
  double tau = 0.0;
  if (phase == WatchPhase::kProbe) {
    tau = std::copysign(p_.release_probe_fs * model_.coulomb()[joint], s.q[joint] > 0 ? -1.0 : 1.0);
    next.joint[joint] = JointAction::kProbe;
    next.probe_torque[joint] = tau;
  } else {
    next.joint[joint] = JointAction::kCut;
  }
  const Action action = phase == WatchPhase::kProbe ? Action::kReleaseProbe : Action::kReleaseWatch;
  const Response& r = record_response(joint, action, s.k, s.t, true, next, true);
  issue(next, s.k);
  phase_[joint] = phase;
  q_released_[joint] = s.q[joint];
  until_k_[joint] = phase == WatchPhase::kZero ? creep_step(joint, r.apply_step)
                                               : r.apply_step + probe_steps(joint, s);
  std::string text;
  if (phase == WatchPhase::kProbe) {
    text = format("joint %d: arm at rest; brake released, probed with %.3f N*m, braked again if "
                  "it moves", joint + 1, tau);
  } else if (phase == WatchPhase::kConfirm) {
    text = format("joint %d: released at zero command after the probe, braked again if it moves",
                  joint + 1);
  } else {
    text = format("joint %d: %s; brake released at zero command, braked again if it moves",
                  joint + 1, p_.release_probe_fs > 0 ? "still under the probe" : "arm at rest");
  }
  raise(Severity::kInfo, joint, FaultClass::kUndetermined, s.k, s.t, std::move(text), action, true);
  alerts_.back().response_index = static_cast<int>(responses_.size()) - 1;
}

const SupervisorStep& Supervisor::step(const JointSample& s, const DetectorResult& det,
                                       const Signature& sig) {
  out_.new_diagnoses = 0;
  out_.new_alerts = 0;
  out_.command.reset();
  for (int i = 0; i < n_; ++i) {
    if (!det.new_detection[i]) continue;
    classifier_.on_detection(i, s.k, s.q[i], s.dq[i]);
    first_eval_k_[i] = s.k + classifier_.first_evaluation_step();
    raise(Severity::kWarning, i, FaultClass::kNone, s.k, s.t,
          format("joint %d: fault detected, |eps| = %.4f N*m", i + 1, det.dead_zone[i]),
          Action::kNone, false);
  }
  classifier_.add(s.k, s.tau_applied, sig.active ? sig.zeta_tau : s.tau_applied, s.q, s.dq,
                  sig.active);

  // The arm at rest under a stop: release the braked, undetermined joints, then watch them.
  if (stop_from_ >= 0 && s.k >= stop_from_ + std::llround(p_.stop_time_s / p_.dt)) {
    const bool rest = s.dq.cwiseAbs().maxCoeff() < p_.rest_speed;
    rest_since_ = rest ? (rest_since_ < 0 ? s.k : rest_since_) : -1;
  }
  // One joint at a time: every other joint held while one is tested.
  bool in_test = std::any_of(phase_.begin(), phase_.end(),
                             [](WatchPhase w) { return w != WatchPhase::kOff; });
  for (int i = 0; i < n_; ++i) {
    if (phase_[i] != WatchPhase::kOff) {
      watch(i, s);
      continue;
    }
    if (in_test || safe_stopped_) continue;
    if (!p_.apply_responses || !p_.release_watch || frozen_[i] || !provisional_taken_[i] ||
        current_[i].committed() || cmd_.joint[i] != JointAction::kBrake || rest_since_ < 0 ||
        s.k < rest_since_ + std::llround(p_.release_after_s / p_.dt)) {
      continue;
    }
    release(i, s, p_.release_probe_fs > 0 ? WatchPhase::kProbe : WatchPhase::kZero);
    in_test = true;
  }

  for (int i = 0; i < n_; ++i) {
    if (!classifier_.armed(i) || frozen_[i] || classifier_.paused(i) || first_eval_k_[i] < 0 ||
        s.k < first_eval_k_[i] ||
        (s.k - first_eval_k_[i]) % p_.classify_period_steps != 0) {
      continue;
    }
    const ClassFit fit = classifier_.evaluate(i);
    if (fit.cls == FaultClass::kNone) continue;
    last_fit_[i] = fit;
    decide(i, fit, s);
  }
  return out_;
}

}  // namespace rfdi
