#include "common/supervise/supervisor.h"

#include <cmath>
#include <cstdio>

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
  return std::abs(now - before) > 0.05 * std::max(std::abs(before), 1e-9);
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
      frozen_(n_, false) {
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
      const double scale = derate_scale(joint, fit.tau_max);
      if (scale < p_.min_time_scale) {
        action = Action::kControlledStop;
        next.stop = true;
        why = format("; no time scale >= %.2f keeps joint %d under tau_max %.3f N*m",
                     p_.min_time_scale, joint + 1, fit.tau_max);
      } else {
        next.time_scale = std::min(next.time_scale, scale);
        why = format("; time scale %.3f", next.time_scale);
      }
      break;
    }
    case Action::kContinueHealthy: next.joint[joint] = JointAction::kCut; break;
    case Action::kControlledStop: next.stop = true; break;
    case Action::kSafeStop:
      for (int j = 0; j < n_; ++j) next.joint[j] = JointAction::kBrake;
      next.stop = true;
      break;
    case Action::kNone: break;
  }
  const bool apply = p_.apply_responses && action != Action::kNone;
  Response r;
  r.joint = action == Action::kControlledStop || action == Action::kSafeStop ? -1 : joint;
  r.action = action;
  r.k = s.k;
  r.apply_step = s.k + p_.latency_steps;
  r.t = s.t;
  r.applied = apply;
  r.time_scale = next.time_scale;
  responses_.push_back(r);
  if (apply) {
    next.apply_step = r.apply_step;
    cmd_ = next;
    out_.command = cmd_;
    frozen_[joint] = true;
  }
  std::string params;
  if (cls == FaultClass::kRamp) params = format(", slope %.4f N*m/s", fit.slope);
  if (cls == FaultClass::kSaturated) params = format(", tau_max %.3f N*m", fit.tau_max);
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
  AccommodationCommand next = cmd_;
  for (int j = 0; j < n_; ++j) next.joint[j] = JointAction::kBrake;
  next.stop = true;
  Response r;
  r.joint = -1;
  r.action = Action::kSafeStop;
  r.k = k;
  r.apply_step = k + p_.latency_steps;
  r.t = t;
  r.applied = p_.apply_responses;
  r.time_scale = next.time_scale;
  responses_.push_back(r);
  if (r.applied) {
    next.apply_step = r.apply_step;
    cmd_ = next;
    out_.command = cmd_;
  }
  raise(Severity::kCritical, -1, FaultClass::kNone, k, t,
        service + " stopped answering (" + why + "): safe_stop " +
            (r.applied ? "applied" : "recommended"),
        Action::kSafeStop, r.applied);
  alerts_.back().response_index = static_cast<int>(responses_.size()) - 1;
  return out_;
}

const SupervisorStep& Supervisor::step(const JointSample& s, const DetectorResult& det,
                                       const Signature& sig) {
  out_.new_diagnoses = 0;
  out_.new_alerts = 0;
  out_.command.reset();
  for (int i = 0; i < n_; ++i) {
    if (!det.new_detection[i]) continue;
    classifier_.on_detection(i, s.k, s.q[i]);
    raise(Severity::kWarning, i, FaultClass::kNone, s.k, s.t,
          format("joint %d: fault detected, |eps| = %.4f N*m", i + 1, det.dead_zone[i]),
          Action::kNone, false);
  }
  if (sig.active) classifier_.add(s.k, s.tau_applied, sig.zeta_tau, s.q, s.dq);
  if (s.k % p_.classify_period_steps != 0) return out_;

  for (int i = 0; i < n_; ++i) {
    if (!classifier_.armed(i) || frozen_[i]) continue;
    const ClassFit fit = classifier_.evaluate(i);
    if (fit.cls == FaultClass::kNone) continue;
    Diagnosis& cur = current_[i];
    bool accept = false, changed = false;
    if (cur.cls == FaultClass::kNone) {
      accept = changed = true;
    } else if (fit.cls != cur.cls) {
      pending_count_[i] = pending_[i] == fit.cls ? pending_count_[i] + 1 : 1;
      pending_[i] = fit.cls;
      accept = changed = pending_count_[i] >= p_.revise_after;
    } else {
      pending_count_[i] = 0;
      // Same class: a refined parameter is a revision too (no new alert).
      accept = (fit.cls == FaultClass::kRamp && param_changed(fit.slope, cur.fit.slope)) ||
               (fit.cls == FaultClass::kSaturated && param_changed(fit.tau_max, cur.fit.tau_max));
    }
    if (!accept) continue;
    pending_count_[i] = 0;
    cur.cls = fit.cls;
    cur.k = s.k;
    cur.t = s.t;
    cur.fit = fit;
    diagnoses_.push_back(cur);
    ++out_.new_diagnoses;
    if (changed) respond(i, fit.cls, fit, s);
  }
  return out_;
}

}  // namespace rfdi
