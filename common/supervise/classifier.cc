#include "common/supervise/classifier.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace rfdi {

std::string_view fault_class_name(FaultClass c) {
  switch (c) {
    case FaultClass::kNone: return "none";
    case FaultClass::kFreeSwinging: return "free_swinging";
    case FaultClass::kLocked: return "locked";
    case FaultClass::kRamp: return "ramp";
    case FaultClass::kSaturated: return "saturated";
    case FaultClass::kUnknown: return "unknown";
  }
  return "?";
}

Classifier::Classifier(int dof, ClassifierParams params)
    : p_(params),
      n_(dof),
      capacity_(static_cast<int>(p_.max_window_s / (p_.dt * p_.decimation)) + 1),
      ring_(dof),
      start_k_(dof, -1),
      q_at_detection_(dof, 0.0) {
  for (auto& r : ring_) {
    r.t.resize(capacity_);
    r.tau.resize(capacity_);
    r.act.resize(capacity_);
    r.dq.resize(capacity_);
    r.q.resize(capacity_);
  }
  order_.resize(capacity_);
  abs_tau_.resize(capacity_);
}

void Classifier::on_detection(int joint, int64_t k, double q) {
  if (start_k_[joint] >= 0) return;
  q_at_detection_[joint] = q;
  start_k_[joint] = k + static_cast<int64_t>(std::llround(p_.settle_s / p_.dt));
}

void Classifier::add(int64_t k, const Vec& tau, const Vec& zeta_tau, const Vec& q,
                     const Vec& dq) {
  if (k % p_.decimation != 0) return;
  for (int i = 0; i < n_; ++i) {
    if (start_k_[i] < 0 || k < start_k_[i]) continue;
    Ring& r = ring_[i];
    const int slot = (r.head + r.size) % capacity_;
    r.t[slot] = k * p_.dt;
    r.tau[slot] = tau[i];
    r.act[slot] = tau[i] - zeta_tau[i];
    r.dq[slot] = dq[i];
    r.q[slot] = q[i];
    if (r.size < capacity_) {
      ++r.size;
    } else {
      r.head = (r.head + 1) % capacity_;
    }
  }
}

ClassFit Classifier::evaluate(int joint) {
  ClassFit fit;
  const Ring& r = ring_[joint];
  const int n = r.size;
  if (n < 2) return fit;
  auto at = [&](const std::vector<double>& v, int j) { return v[(r.head + j) % capacity_]; };
  fit.window_s = at(r.t, n - 1) - at(r.t, 0);
  if (fit.window_s + 1e-9 < p_.min_window_s) return fit;

  double s_tau2 = 0, s_act2 = 0, s_tau = 0, max_dq = 0, s_t = 0, s_act = 0;
  for (int j = 0; j < n; ++j) {
    const double tau = at(r.tau, j), act = at(r.act, j);
    s_tau += tau;
    s_tau2 += tau * tau;
    s_act2 += act * act;
    s_t += at(r.t, j);
    s_act += act;
    max_dq = std::max(max_dq, std::abs(at(r.dq, j)));
  }
  const double rms_tau = std::sqrt(s_tau2 / n);
  const double tau_std = std::sqrt(std::max(0.0, s_tau2 / n - (s_tau / n) * (s_tau / n)));
  fit.tolerance = std::max(p_.abs_tolerance, p_.rel_tolerance * rms_tau);
  fit.rms_free = std::sqrt(s_act2 / n);

  // Ramp: least-squares line act = a + b (t - t_mean).
  const double t_mean = s_t / n, act_mean = s_act / n;
  double stt = 0, sta = 0;
  for (int j = 0; j < n; ++j) {
    const double dt = at(r.t, j) - t_mean;
    stt += dt * dt;
    sta += dt * (at(r.act, j) - act_mean);
  }
  const double b = stt > 0 ? sta / stt : 0.0;
  // Residual of the line, and its lag-1 autocorrelation for the effective sample size below.
  double sres = 0, lag1 = 0, prev = 0;
  for (int j = 0; j < n; ++j) {
    const double e = at(r.act, j) - act_mean - b * (at(r.t, j) - t_mean);
    sres += e * e;
    if (j > 0) lag1 += e * prev;
    prev = e;
  }
  fit.rms_ramp = std::sqrt(sres / n);
  const double se_b = n > 2 && stt > 0 ? std::sqrt(sres / (n - 2) / stt) : INFINITY;
  fit.t_stat = se_b > 0 ? std::abs(b) / se_b : INFINITY;
  fit.slope = b;
  fit.ramp_start = b != 0 ? t_mean - act_mean / b : 0.0;
  const bool ramp_ok =
      fit.t_stat >= p_.ramp_min_t_stat && std::abs(b) * fit.window_s >= p_.abs_tolerance;

  // Saturation: minimize sum (act - clamp(tau, +-m))^2 over m. With the samples sorted by |tau|,
  // for m between two consecutive |tau| the samples below contribute (act - tau)^2 and those above
  // (sgn(tau) act - m)^2, so the best m there is the mean of sgn(tau) act over those above.
  for (int j = 0; j < n; ++j) {
    order_[j] = j;
    abs_tau_[j] = std::abs(at(r.tau, j));
  }
  std::sort(order_.begin(), order_.begin() + n,
            [&](int a, int c) { return abs_tau_[a] < abs_tau_[c]; });
  double below = 0;  // sum (act - tau)^2 over the lower set
  double up_sum = 0, up_sq = 0;
  for (int j = 0; j < n; ++j) {
    const double sa = std::copysign(1.0, at(r.tau, j)) * at(r.act, j);
    up_sum += sa;
    up_sq += sa * sa;
  }
  double best = INFINITY, best_m = 0;
  for (int j = 0; j <= n; ++j) {  // lower set: order_[0, j)
    const int m_up = n - j;
    const double lo = j == 0 ? 0.0 : abs_tau_[order_[j - 1]];
    const double hi = j == n ? lo : abs_tau_[order_[j]];
    double m = m_up > 0 ? std::clamp(up_sum / m_up, lo, hi) : lo;
    const double cost = below + up_sq - 2 * m * up_sum + m_up * m * m;
    if (cost < best) {
      best = cost;
      best_m = m;
    }
    if (j == n) break;
    const int o = order_[j];
    const double tau = at(r.tau, o), act = at(r.act, o);
    const double sa = std::copysign(1.0, tau) * act;
    below += (act - tau) * (act - tau);
    up_sum -= sa;
    up_sq -= sa * sa;
  }
  fit.rms_saturated = std::sqrt(std::max(0.0, best) / n);
  fit.tau_max = best_m;
  int over = 0;
  for (int j = 0; j < n; ++j) over += abs_tau_[j] > best_m + p_.abs_tolerance;
  const bool sat_ok = best_m > p_.abs_tolerance && over >= p_.saturation_min_fraction * n;

  // Model selection by BIC with an effective sample size: the residuals are correlated (the
  // observer and the velocity filter smooth them), so n is discounted by the lag-1
  // autocorrelation of the line's residual.
  const double rho = sres > 0 ? std::clamp(lag1 / sres, 0.0, 0.99) : 0.0;
  const double n_eff = std::max(2.0, n * (1 - rho) / (1 + rho));
  fit.n_eff = n_eff;
  auto bic = [&](double rms, int k) {
    return n_eff * std::log(std::max(rms * rms, 1e-12)) + p_.bic_penalty * k * std::log(n_eff);
  };
  const double s_free = bic(fit.rms_free, 0);
  const double s_ramp = ramp_ok ? bic(fit.rms_ramp, 2) : INFINITY;
  const double s_sat = sat_ok ? bic(fit.rms_saturated, 1) : INFINITY;
  fit.bic_free = s_free;
  fit.bic_ramp = s_ramp;
  fit.bic_saturated = s_sat;

  // Locked: the encoder barely moves over the whole window while the command varies.
  double q_min = q_at_detection_[joint], q_max = q_at_detection_[joint];
  for (int j = 0; j < n; ++j) {
    q_min = std::min(q_min, at(r.q, j));
    q_max = std::max(q_max, at(r.q, j));
  }
  fit.travel = q_max - q_min;
  const bool still = fit.window_s >= p_.locked_min_window_s &&
                     fit.travel <= p_.locked_max_travel && max_dq <= p_.locked_max_speed &&
                     tau_std >= p_.locked_min_tau_std;

  // Posterior odds of the best model against the runner-up, from their BIC difference.
  auto odds = [](double best, double other) {
    return std::isfinite(other) ? 1.0 / (1.0 + std::exp(-(other - best) / 2.0)) : 1.0;
  };
  const double best_bic = std::min({s_free, s_ramp, s_sat});
  const double best_rms = best_bic == s_free ? fit.rms_free
                          : best_bic == s_ramp ? fit.rms_ramp
                                           : fit.rms_saturated;
  // A locked joint and a free-swinging joint stalled on friction both give zeta = tau; only the
  // torque the locked joint takes from the moving links (coupling) tells them apart. With nothing
  // moving the two are indistinguishable, and the class with the safer response is chosen.
  if (still && fit.rms_free > p_.abs_tolerance) {
    fit.cls = FaultClass::kLocked;
    fit.confidence = std::clamp(1.0 - fit.travel / p_.locked_max_travel, 0.0, 1.0);
  } else if (best_rms > fit.tolerance) {
    fit.cls = FaultClass::kUnknown;
    fit.confidence = std::clamp(best_rms / fit.tolerance - 1.0, 0.0, 1.0);
  } else if (best_bic == s_ramp) {
    fit.cls = FaultClass::kRamp;
    fit.confidence = odds(s_ramp, std::min(s_free, s_sat));
  } else if (best_bic == s_sat) {
    fit.cls = FaultClass::kSaturated;
    fit.confidence = odds(s_sat, std::min(s_free, s_ramp));
  } else {
    fit.cls = FaultClass::kFreeSwinging;
    fit.confidence = odds(s_free, std::min(s_ramp, s_sat));
  }
  if (fit.cls != FaultClass::kRamp) fit.slope = fit.ramp_start = 0.0;
  if (fit.cls != FaultClass::kSaturated) fit.tau_max = 0.0;
  return fit;
}

}  // namespace rfdi
