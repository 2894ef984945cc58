#include "common/supervise/classifier.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/LU>

namespace rfdi {

std::string_view fault_class_name(FaultClass c) {
  switch (c) {
    case FaultClass::kNone: return "none";
    case FaultClass::kFreeSwinging: return "free_swinging";
    case FaultClass::kLocked: return "locked";
    case FaultClass::kRamp: return "ramp";
    case FaultClass::kSaturated: return "saturated";
    case FaultClass::kUnknown: return "unknown";
    case FaultClass::kUndetermined: return "undetermined";
  }
  return "?";
}

int tie_rank(FaultClass c) {
  switch (c) {
    case FaultClass::kRamp: return 5;
    case FaultClass::kFreeSwinging: return 4;
    case FaultClass::kUnknown: return 3;
    case FaultClass::kLocked: return 2;
    case FaultClass::kSaturated: return 1;
    default: return 0;
  }
}

Classifier::Classifier(int dof, ClassifierParams params)
    : p_(params),
      n_(dof),
      capacity_(static_cast<int>(p_.max_window_s / (p_.dt * p_.decimation)) + 1),
      ring_(dof),
      start_k_(dof, -1),
      q_at_detection_(dof, 0.0),
      speed_before_stop_(dof, 0.0),
      t_detection_(dof, 0.0),
      history_(dof),
      creep_history_(dof),
      fast_history_(dof),
      stopped_fast_(dof, false),
      pre_c_smooth_(dof, 0.0),
      pre_creep_lo_(dof, 0.0),
      pre_creep_hi_(dof, 0.0),
      pre_c_fresh_(dof, true),
      paused_(dof, false),
      pre_(dof),
      friction_scale_(dof, 0.0) {
  for (auto& r : ring_) {
    r.t.resize(capacity_);
    r.tau.resize(capacity_);
    r.act.resize(capacity_);
    r.dq.resize(capacity_);
    r.q.resize(capacity_);
    r.creep.resize(capacity_);
    r.sorted.resize(capacity_);
    for (MonoQueue* m : {&r.q_max, &r.q_min, &r.dq_max, &r.creep_max, &r.creep_min}) {
      m->slots.resize(capacity_);
    }
  }
  order_.resize(capacity_);
  abs_tau_.resize(capacity_);
}

void Classifier::on_detection(int joint, int64_t k, double q, double dq) {
  if (start_k_[joint] >= 0) return;
  q_at_detection_[joint] = q;
  // Walk back from the detection while the position stays within the travel limit of where it
  // is now; the speed is that of the three samples before the freeze.
  const double limit = p_.locked_max_travel[joint];
  int frozen = 0;  // samples back from the newest that are within the limit
  while (frozen < history_size_) {
    const int idx = (history_head_ - 1 - frozen + 2 * kHistory) % kHistory;
    if (std::abs(history_[joint][idx] - q) > limit) break;
    ++frozen;
  }
  double speed = std::abs(dq);
  if (frozen >= 1 && frozen + 3 <= history_size_) {
    const int at_freeze = (history_head_ - frozen + 2 * kHistory) % kHistory;
    const int before = (history_head_ - frozen - 3 + 2 * kHistory) % kHistory;
    speed = std::abs(history_[joint][at_freeze] - history_[joint][before]) / (3 * p_.dt * p_.decimation);
  }
  speed_before_stop_[joint] = speed;
  stopped_fast_[joint] = stopped_faster_than_friction(joint, q, frozen);
  // The twin's creep over the frozen stretch, oldest sample first; the window's continues it.
  {
    double x = 0, lo = 0, hi = 0;
    for (int back = frozen - 1; back >= 0; --back) {
      const int idx = (history_head_ - 1 - back + 2 * kHistory) % kHistory;
      x += creep_history_[joint][idx] * p_.dt * p_.decimation;
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
    ring_[joint].creep_pos = x;
    pre_creep_lo_[joint] = lo;
    pre_creep_hi_[joint] = hi;
  }
  // c from the samples before the detection, if it is resolved.
  {
    const PreSums& ps = pre_[joint];
    double c = 0.0;
    if (ps.n > 2 && ps.ff > 0) {
      c = ps.fz / ps.ff;
      const double sres = std::max(0.0, ps.zz - c * ps.fz);
      const double lag = ps.lag_zz - c * (ps.lag_zf + ps.lag_fz) + c * c * ps.lag_ff;
      const double rho = sres > 0 ? std::clamp(lag / sres, 0.0, 0.99) : 0.0;
      const double n_eff = std::max(2.0, ps.n * (1 - rho) / (1 + rho));
      const double se = std::sqrt(sres / (ps.n - 1) / ps.ff * ps.n / n_eff);
      if (!(std::abs(c) >= p_.friction_min_t_stat * se)) c = 0.0;
    }
    friction_scale_[joint] = c;
  }
  t_detection_[joint] = k * p_.dt;
  start_k_[joint] = k + static_cast<int64_t>(std::llround(p_.settle_s / p_.dt));
}

bool Classifier::stopped_faster_than_friction(int joint, double q, int frozen) const {
  const double limit = p_.locked_max_travel[joint];
  if (frozen < 1) return false;
  const auto at = [&](int back) {  // the position `back` steps before the newest
    return fast_history_[joint][(fast_head_ - 1 - back + 2 * kFastHistory) % kFastHistory];
  };
  // The freeze at full rate: the oldest of the newest steps within a third of the limit (a
  // couple of counts) of where the newest kStopMinFrozen are; a coasting joint's last stretch
  // within the whole limit would be taken for frozen, and its deceleration missed.
  if (fast_size_ < kStopMinFrozen) return false;
  double q_ref = 0;
  for (int b = 0; b < kStopMinFrozen; ++b) q_ref += at(b);
  q_ref /= kStopMinFrozen;
  int fz = 0;
  while (fz < fast_size_ && std::abs(at(fz) - q_ref) <= limit / 3) ++fz;
  if (fz < kStopMinFrozen || fz + kStopFit > fast_size_) return false;
  // Where it froze: the mean of the frozen steps.
  double q_f = 0;
  for (int b = 0; b < fz; ++b) q_f += at(b);
  q_f /= fz;
  // The parabola through the kStopFit steps before, in x = t - t_last (s), x <= 0:
  // q = b0 + b1 x + b2 x^2, so b1 is the speed and 2 b2 the acceleration at its last step.
  Eigen::Matrix3d xtx = Eigen::Matrix3d::Zero();
  Eigen::Vector3d xty = Eigen::Vector3d::Zero();
  for (int j = 0; j < kStopFit; ++j) {
    const double x = -j * p_.dt, y = at(fz + j) - q_f;
    const Eigen::Vector3d row(1.0, x, x * x);
    xtx.noalias() += row * row.transpose();
    xty.noalias() += row * y;
  }
  const Eigen::Matrix3d cov = xtx.inverse();
  const Eigen::Vector3d b = cov * xty;
  double ssr = 0;
  for (int j = 0; j < kStopFit; ++j) {
    const double x = -j * p_.dt, e = at(fz + j) - q_f - (b[0] + b[1] * x + b[2] * x * x);
    ssr += e * e;
  }
  // The noise: the fit's residual, and no less than the encoder's. A residual well above the
  // encoder's is a motion the parabola does not describe (the fault's onset within the fitted
  // steps: the acceleration changed): no test.
  const double sigma = p_.position_noise[joint];
  const double s2 = std::max(ssr / (kStopFit - 3), sigma * sigma);
  const double se_d = std::sqrt(s2 * cov(0, 0) + s2 / fz), se_v = std::sqrt(s2 * cov(1, 1));
  const double se_a = 2 * std::sqrt(s2 * cov(2, 2));
  const double v = std::abs(b[1]) - 3 * se_v;
  if (!(v > 0)) return false;
  // The deceleration it was under (positive: slowing), at its most: a free or ramp joint slows
  // no faster than that on its way to rest.
  const double decel = std::max(0.0, -2 * b[2] * (b[1] > 0 ? 1 : -1)) + 3 * se_a;
  const double d = std::abs(b[0]) + 3 * se_d;
  return v * v > kStopMargin * 2 * decel * d;
}

void Classifier::resume(int joint, int64_t k) {
  if (!paused_[joint]) return;
  paused_[joint] = false;
  ring_[joint].c_fresh = true;
  if (start_k_[joint] >= 0) {
    start_k_[joint] = std::max(start_k_[joint], k + static_cast<int64_t>(std::llround(p_.settle_s / p_.dt)));
  }
}

int64_t Classifier::first_evaluation_step() const {
  return static_cast<int64_t>(std::llround((p_.settle_s + p_.min_window_s) / p_.dt)) +
         p_.decimation;
}

void Classifier::add(int64_t k, const Vec& tau, const Vec& zeta_tau, const Vec& q,
                     const Vec& dq, bool signature_active) {
  for (int i = 0; i < n_; ++i) fast_history_[i][fast_head_] = q[i];
  fast_head_ = (fast_head_ + 1) % kFastHistory;
  fast_size_ = std::min(fast_size_ + 1, kFastHistory);
  if (k % p_.decimation != 0) return;
  for (int i = 0; i < n_; ++i) {
    history_[i][history_head_] = q[i];
    double v = 0.0;
    if (signature_active && start_k_[i] < 0) {
      bool fresh = pre_c_fresh_[i];
      v = creep_speed(i, creep_torque(i, tau[i] - zeta_tau[i], dq[i], pre_c_smooth_[i], fresh), dq[i]);
      pre_c_fresh_[i] = fresh;
    }
    creep_history_[i][history_head_] = v;
  }
  history_head_ = (history_head_ + 1) % kHistory;
  history_size_ = std::min(history_size_ + 1, kHistory);
  if (!signature_active) return;
  if (first_k_ < 0) first_k_ = k;
  const bool fit_friction = (k - first_k_) * p_.dt >= p_.friction_fit_after_s;
  for (int i = 0; i < n_; ++i) {
    if (start_k_[i] < 0 && fit_friction) {
      PreSums& ps = pre_[i];
      const double f = model_friction(i, dq[i]), z = zeta_tau[i];
      if (ps.n > 0) {
        ps.lag_zz += z * ps.z_prev;
        ps.lag_zf += z * ps.f_prev;
        ps.lag_fz += f * ps.z_prev;
        ps.lag_ff += f * ps.f_prev;
      }
      ps.n += 1;
      ps.fz += f * z;
      ps.ff += f * f;
      ps.zz += z * z;
      ps.z_prev = z;
      ps.f_prev = f;
    }
    if (start_k_[i] < 0 || k < start_k_[i] || paused_[i]) continue;
    Ring& r = ring_[i];
    bool turned_over = false;
    if (r.size == capacity_) {  // the oldest sample leaves the window
      const int o = r.head;
      remove_from_sums(i, o, r.size > 1 ? (o + 1) % capacity_ : -1);
      for (MonoQueue* m : {&r.q_max, &r.q_min, &r.dq_max, &r.creep_max, &r.creep_min}) mono_pop(*m, o);
      const SortedSample key{std::abs(r.tau[o]), std::copysign(1.0, r.tau[o]) * r.act[o]};
      auto* first = r.sorted.data();
      auto* it = std::lower_bound(first, first + r.size, key.abs_tau,
                                  [](const SortedSample& x, double v) { return x.abs_tau < v; });
      while (it->abs_tau != key.abs_tau || it->sa != key.sa) ++it;  // it is there
      std::move(it + 1, first + r.size, it);
      r.head = (r.head + 1) % capacity_;
      --r.size;
      turned_over = r.head == 0;
    }
    const int slot = (r.head + r.size) % capacity_;
    r.t[slot] = k * p_.dt;
    r.tau[slot] = tau[i];
    r.act[slot] = tau[i] - zeta_tau[i];
    r.dq[slot] = dq[i];
    r.q[slot] = q[i];
    add_to_sums(i, slot, r.size > 0 ? (slot - 1 + capacity_) % capacity_ : -1);
    mono_push(r.q_max, slot, [&](int s) { return r.q[s]; });
    mono_push(r.q_min, slot, [&](int s) { return -r.q[s]; });
    mono_push(r.dq_max, slot, [&](int s) { return std::abs(r.dq[s]); });
    // The free twin's creep (see the header): the torque the joint takes less the model's
    // friction at its velocity estimate, smoothed, mapped to the creep speed and integrated.
    r.creep_pos += creep_speed(i, creep_torque(i, r.act[slot], dq[i], r.c_smooth, r.c_fresh), dq[i]) *
                   p_.dt * p_.decimation;
    r.creep[slot] = r.creep_pos;
    mono_push(r.creep_max, slot, [&](int s) { return r.creep[s]; });
    mono_push(r.creep_min, slot, [&](int s) { return -r.creep[s]; });
    // Into the saturation order, after the samples of equal |tau| (a stable sort's order).
    const SortedSample in{std::abs(r.tau[slot]), std::copysign(1.0, r.tau[slot]) * r.act[slot]};
    auto* first = r.sorted.data();
    auto* it = std::upper_bound(first, first + r.size, in.abs_tau,
                                [](double v, const SortedSample& x) { return v < x.abs_tau; });
    std::move_backward(it, first + r.size, first + r.size + 1);
    *it = in;
    ++r.size;
    if (turned_over) rebuild_sums(i);
  }
}

double Classifier::smoothed_friction(int joint, double dq) const {
  const double fd = p_.friction_viscous[joint], fs = p_.friction_coulomb[joint], vs = p_.coulomb_smoothing;
  if (!std::isfinite(fd) || !std::isfinite(fs)) return 0.0;
  return fd * dq + fs * (vs > 0 ? std::tanh(dq / vs) : (dq > 0) - (dq < 0));
}

double Classifier::creep_torque(int joint, double act, double dq, double& smooth, bool& fresh) const {
  const double c = act - smoothed_friction(joint, dq);
  if (fresh) {
    smooth = c;
    fresh = false;
  } else {
    smooth += std::min(1.0, p_.dt * p_.decimation / p_.locked_creep_smoothing_s) * (c - smooth);
  }
  return smooth;
}

double Classifier::creep_speed(int joint, double c, double dq) const {
  const double vs = p_.coulomb_smoothing, fs = p_.friction_coulomb[joint];
  // Only while the joint is as good as still: a moving one's torque is its own deceleration.
  if (!(vs > 0) || !(fs > 0) || std::abs(dq) > p_.locked_max_speed) return 0.0;
  // Capped at atanh(tanh 3): a torque above f_s moves a free joint off, faster than any creep.
  constexpr double kCap = 0.99505475368673;  // tanh(3)
  const double ratio = std::min(std::abs(c) / (fs * (1 + p_.locked_creep_friction_margin)), kCap);
  return std::copysign(vs * std::atanh(ratio), c);
}

double Classifier::model_friction(int joint, double dq) const {
  const double fd = p_.friction_viscous[joint], fs = p_.friction_coulomb[joint];
  if (!std::isfinite(fd) || !std::isfinite(fs)) return 0.0;
  return fd * dq + (std::abs(dq) > p_.locked_max_speed ? std::copysign(fs, dq) : 0.0);
}

void Classifier::add_to_sums(int joint, int slot, int prev_slot) {
  const Ring& r = ring_[joint];
  Sums& s = ring_[joint].sums;
  const double u = r.t[slot] - t_detection_[joint], a = r.act[slot], tau = r.tau[slot];
  s.u += u;
  s.uu += u * u;
  s.a += a;
  s.aa += a * a;
  s.ua += u * a;
  s.tau += tau;
  s.tau2 += tau * tau;
  if (prev_slot < 0) return;
  const double up = r.t[prev_slot] - t_detection_[joint], ap = r.act[prev_slot];
  s.lag_aa += a * ap;
  s.lag_ua += u * ap;
  s.lag_au += a * up;
  s.lag_uu += u * up;
}

void Classifier::remove_from_sums(int joint, int slot, int next_slot) {
  const Ring& r = ring_[joint];
  Sums& s = ring_[joint].sums;
  const double u = r.t[slot] - t_detection_[joint], a = r.act[slot], tau = r.tau[slot];
  s.u -= u;
  s.uu -= u * u;
  s.a -= a;
  s.aa -= a * a;
  s.ua -= u * a;
  s.tau -= tau;
  s.tau2 -= tau * tau;
  if (next_slot < 0) return;
  const double un = r.t[next_slot] - t_detection_[joint], an = r.act[next_slot];
  s.lag_aa -= an * a;
  s.lag_ua -= un * a;
  s.lag_au -= an * u;
  s.lag_uu -= un * u;
}

// Exactly the sums of the samples in order, as if they had only ever been added.
void Classifier::rebuild_sums(int joint) {
  Ring& r = ring_[joint];
  r.sums = Sums{};
  for (int j = 0; j < r.size; ++j) {
    const int slot = (r.head + j) % capacity_;
    add_to_sums(joint, slot, j > 0 ? (slot - 1 + capacity_) % capacity_ : -1);
  }
}

template <typename F>
void Classifier::for_each_segment(const Ring& r, F f) const {
  const int end = r.head + r.size;
  f(r.head, std::min(end, capacity_));
  if (end > capacity_) f(0, end - capacity_);
}

template <typename Key>
void Classifier::mono_push(MonoQueue& m, int slot, Key key) const {
  const double v = key(slot);
  while (m.size > 0 && key(m.slots[(m.head + m.size - 1) % capacity_]) <= v) --m.size;
  m.slots[(m.head + m.size) % capacity_] = slot;
  ++m.size;
}

void Classifier::mono_pop(MonoQueue& m, int slot) const {
  if (m.size > 0 && m.slots[m.head] == slot) {
    m.head = (m.head + 1) % capacity_;
    --m.size;
  }
}

void Classifier::count_over(int joint, Stats& st) const {
  const Ring& r = ring_[joint];
  const double threshold = st.best_m + p_.abs_tolerance;
  int pos = 0, neg = 0;
  for_each_segment(r, [&](int first, int last) {
    for (int j = first; j < last; ++j) {
      const double tau = r.tau[j];
      pos += tau > threshold;
      neg += tau < -threshold;
    }
  });
  st.over = pos + neg;
  st.over_pos = pos;
  st.over_neg = neg;
}

ClassFit Classifier::evaluate(int joint) {
  const Ring& r = ring_[joint];
  ClassFit fit;
  const int n = r.size;
  if (n < 2) return fit;
  const int first = r.head, last = (r.head + n - 1) % capacity_;
  fit.window_s = r.t[last] - r.t[first];
  if (fit.window_s + 1e-9 < p_.min_window_s) return fit;

  Stats st;
  st.n = n;
  st.window_s = fit.window_s;
  st.t_end = r.t[last];
  const Sums& s = r.sums;
  const double td = t_detection_[joint];
  st.rms_tau = std::sqrt(s.tau2 / n);
  st.tau_std = std::sqrt(std::max(0.0, s.tau2 / n - (s.tau / n) * (s.tau / n)));
  st.rms_free = std::sqrt(std::max(0.0, s.aa) / n);
  // The line about the means, from the raw sums.
  const double u_mean = s.u / n;
  st.act_mean = s.a / n;
  st.t_mean = td + u_mean;
  st.stt = std::max(0.0, s.uu - s.u * u_mean);
  const double sta = s.ua - s.u * st.act_mean;
  st.b = st.stt > 0 ? sta / st.stt : 0.0;
  const double saa = std::max(0.0, s.aa - s.a * st.act_mean);
  st.sres = std::max(0.0, saa - 2 * st.b * sta + st.b * st.b * st.stt);
  // Lag-1 products of the line's residual e = alpha - b beta (alpha = a - mean, beta = u - mean)
  // over the n - 1 consecutive pairs; the pairs' sums of a and u are the window's less its
  // newest (the earlier of each pair) or its oldest (the later) sample.
  const double a_first = r.act[first], a_last = r.act[last];
  const double u_first = r.t[first] - td, u_last = r.t[last] - td;
  const double am = st.act_mean, um = u_mean, m = n - 1;
  const double a_cur = s.a - a_first, a_prev = s.a - a_last;
  const double u_cur = s.u - u_first, u_prev = s.u - u_last;
  const double s_aa = s.lag_aa - am * (a_prev + a_cur) + m * am * am;
  const double s_ab = s.lag_au - am * u_prev - um * a_cur + m * am * um;
  const double s_ba = s.lag_ua - um * a_prev - am * u_cur + m * am * um;
  const double s_bb = s.lag_uu - um * (u_prev + u_cur) + m * um * um;
  st.lag1 = s_aa - st.b * (s_ab + s_ba) + st.b * st.b * s_bb;
  // The ray from the detection.
  st.srr = s.uu;
  st.g_ray = st.srr > 0 ? s.ua / st.srr : 0.0;
  st.sres_ray = std::max(0.0, s.aa - 2 * st.g_ray * s.ua + st.g_ray * st.g_ray * s.uu);

  // Saturation over the samples kept sorted by |tau| (see evaluate_batch()); (act - tau)^2 is
  // (sgn(tau) act - |tau|)^2.
  const SortedSample* srt = r.sorted.data();
  double up_sum = 0, up_sq = 0;
  for (int j = 0; j < n; ++j) {
    up_sum += srt[j].sa;
    up_sq += srt[j].sa * srt[j].sa;
  }
  double below = 0, best = INFINITY, best_m = 0;
  for (int j = 0; j <= n; ++j) {
    const int m_up = n - j;
    const double lo = j == 0 ? 0.0 : srt[j - 1].abs_tau;
    const double hi = j == n ? lo : srt[j].abs_tau;
    // clamp(up_sum / m_up, lo, hi), dividing only when the mean lies inside (seldom).
    const double mm = m_up == 0            ? lo
                      : up_sum <= lo * m_up ? lo
                      : up_sum >= hi * m_up ? hi
                                            : std::clamp(up_sum / m_up, lo, hi);
    const double cost = below + up_sq - 2 * mm * up_sum + m_up * mm * mm;
    if (cost < best) {
      best = cost;
      best_m = mm;
    }
    if (j == n) break;
    const double sa = srt[j].sa, d = sa - srt[j].abs_tau;
    below += d * d;
    // Every later clamp level costs at least `below` (the upper part is a sum of squares): none
    // can beat the best once `below` reaches it. (The cost's expanded form rounds to within
    // ~1e-15 up_sq of the sum of squares; the margin keeps the result that of the full scan.)
    if (below - 1e-12 * up_sq >= best) break;
    up_sum -= sa;
    up_sq -= sa * sa;
  }
  st.best_cost = best;
  st.best_m = best_m;
  count_over(joint, st);
  st.q_min = std::min(q_at_detection_[joint], r.q[r.q_min.slots[r.q_min.head]]);
  st.q_max = std::max(q_at_detection_[joint], r.q[r.q_max.slots[r.q_max.head]]);
  st.max_dq = std::abs(r.dq[r.dq_max.slots[r.dq_max.head]]);
  st.creep_range = std::max(pre_creep_hi_[joint], r.creep[r.creep_max.slots[r.creep_max.head]]) -
                   std::min(pre_creep_lo_[joint], r.creep[r.creep_min.slots[r.creep_min.head]]);
  return decide(joint, st);
}

// The direct fit: every sum in its own pass over the window, the saturation fit on a sort.
ClassFit Classifier::evaluate_batch(int joint) {
  ClassFit fit;
  const Ring& r = ring_[joint];
  const int n = r.size;
  if (n < 2) return fit;
  auto at = [&](const std::vector<double>& v, int j) { return v[(r.head + j) % capacity_]; };
  fit.window_s = at(r.t, n - 1) - at(r.t, 0);
  if (fit.window_s + 1e-9 < p_.min_window_s) return fit;

  Stats st;
  st.n = n;
  st.window_s = fit.window_s;
  st.t_end = at(r.t, n - 1);
  double s_tau2 = 0, s_act2 = 0, s_tau = 0, s_t = 0, s_act = 0;
  for (int j = 0; j < n; ++j) {
    const double tau = at(r.tau, j), act = at(r.act, j);
    s_tau += tau;
    s_tau2 += tau * tau;
    s_act2 += act * act;
    s_t += at(r.t, j);
    s_act += act;
  }
  st.rms_tau = std::sqrt(s_tau2 / n);
  st.tau_std = std::sqrt(std::max(0.0, s_tau2 / n - (s_tau / n) * (s_tau / n)));
  st.rms_free = std::sqrt(s_act2 / n);

  // Ramp: least-squares line act = a + b (t - t_mean).
  const double t_mean = s_t / n, act_mean = s_act / n;
  double stt = 0, sta = 0;
  for (int j = 0; j < n; ++j) {
    const double dt = at(r.t, j) - t_mean;
    stt += dt * dt;
    sta += dt * (at(r.act, j) - act_mean);
  }
  const double b = stt > 0 ? sta / stt : 0.0;
  // Residual of the line, and its lag-1 autocorrelation for the effective sample size.
  double sres = 0, lag1 = 0, prev = 0;
  for (int j = 0; j < n; ++j) {
    const double e = at(r.act, j) - act_mean - b * (at(r.t, j) - t_mean);
    sres += e * e;
    if (j > 0) lag1 += e * prev;
    prev = e;
  }
  st.t_mean = t_mean;
  st.act_mean = act_mean;
  st.stt = stt;
  st.b = b;
  st.sres = sres;
  st.lag1 = lag1;
  // The ray through zero at the detection.
  double srr = 0, sra = 0;
  for (int j = 0; j < n; ++j) {
    const double dt = at(r.t, j) - t_detection_[joint];
    srr += dt * dt;
    sra += dt * at(r.act, j);
  }
  const double g_ray = srr > 0 ? sra / srr : 0.0;
  double sres_ray = 0;
  for (int j = 0; j < n; ++j) {
    const double e = at(r.act, j) - g_ray * (at(r.t, j) - t_detection_[joint]);
    sres_ray += e * e;
  }
  st.srr = srr;
  st.g_ray = g_ray;
  st.sres_ray = sres_ray;

  // Saturation: minimize sum (act - clamp(tau, +-m))^2 over m. With the samples sorted by |tau|,
  // for m between two consecutive |tau| the samples below contribute (act - tau)^2 and those above
  // (sgn(tau) act - m)^2, so the best m there is the mean of sgn(tau) act over those above.
  for (int j = 0; j < n; ++j) {
    order_[j] = j;
    abs_tau_[j] = std::abs(at(r.tau, j));
  }
  // Equal |tau| in the order of the window, as evaluate() keeps them.
  std::sort(order_.begin(), order_.begin() + n, [&](int a, int c) {
    return abs_tau_[a] < abs_tau_[c] || (abs_tau_[a] == abs_tau_[c] && a < c);
  });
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
  st.best_cost = best;
  st.best_m = best_m;
  count_over(joint, st);
  st.q_min = st.q_max = q_at_detection_[joint];
  for (int j = 0; j < n; ++j) {
    st.q_min = std::min(st.q_min, at(r.q, j));
    st.q_max = std::max(st.q_max, at(r.q, j));
    st.max_dq = std::max(st.max_dq, std::abs(at(r.dq, j)));
  }
  double creep_max = pre_creep_hi_[joint], creep_min = pre_creep_lo_[joint];
  for (int j = 0; j < n; ++j) {
    creep_max = std::max(creep_max, at(r.creep, j));
    creep_min = std::min(creep_min, at(r.creep, j));
  }
  st.creep_range = creep_max - creep_min;
  return decide(joint, st);
}

// Every class's score from the window's statistics, and the candidates (see the header).
ClassFit Classifier::decide(int joint, const Stats& st) const {
  ClassFit fit;
  const int n = st.n;
  fit.window_s = st.window_s;
  fit.tolerance =
      std::max({p_.abs_tolerance, p_.rel_tolerance * st.rms_tau, p_.noise_floor[joint]});
  fit.rms_free = st.rms_free;
  const double tau_std = st.tau_std, max_dq = st.max_dq;
  const double t_mean = st.t_mean, act_mean = st.act_mean, stt = st.stt, b = st.b;
  const double sres = st.sres, lag1 = st.lag1, srr = st.srr, g_ray = st.g_ray;
  const double sres_ray = st.sres_ray;
  fit.rms_ramp = std::sqrt(sres / n);
  const double se_b = n > 2 && stt > 0 ? std::sqrt(sres / (n - 2) / stt) : INFINITY;
  fit.t_stat = se_b > 0 ? std::abs(b) / se_b : INFINITY;
  fit.slope = b;
  fit.ramp_start = b != 0 ? t_mean - act_mean / b : 0.0;
  // The ray through zero at the detection, act = g (t - T_detection): a ramp seen from its start
  // has one parameter, and its slope is known twice as well as the free line's.
  const double se_ray = n > 1 && srr > 0 ? std::sqrt(sres_ray / (n - 1) / srr) : INFINITY;
  // A ramp starts at zero torque at its onset, which its detection follows closely: the line
  // must pass near zero by the detection time (within the tolerance, or ramp_max_onset_lead_s
  // of travel along it).
  // "Near": within abs_tolerance or three standard errors of the line's value there (the line's
  // own statistics, not the noise floor: a saturated joint's clamp is often below that floor).
  const double at_detection = act_mean + b * (t_detection_[joint] - t_mean);
  const double lead = (t_detection_[joint] - t_mean) / std::max(fit.window_s, 1e-9);
  const double se_line = std::sqrt(sres / std::max(1, n - 2) / std::max(2.0, n * 0.5)) *
                         std::sqrt(1.0 + 12.0 * lead * lead);
  const bool starts_near_zero =
      std::abs(at_detection) <= std::max(p_.abs_tolerance, 3.0 * se_line) +
                                    std::min(std::abs(b), p_.ramp_max_slope) *
                                        p_.ramp_max_onset_lead_s;
  // A ramp of interest is no steeper than ramp_max_slope: a short window's steep line is a step.
  const bool line_ok = std::abs(b) <= p_.ramp_max_slope && fit.t_stat >= p_.ramp_min_t_stat &&
                       std::abs(b) * fit.window_s >= p_.abs_tolerance && starts_near_zero;
  const double rms_ray = std::sqrt(sres_ray / n);
  const double t_end = st.t_end;
  const bool ray_ok = std::isfinite(se_ray) && std::abs(g_ray) <= p_.ramp_max_slope &&
                      std::abs(g_ray) >= p_.ramp_min_t_stat * se_ray &&
                      std::abs(g_ray) * (t_end - t_detection_[joint]) >= p_.abs_tolerance;
  const bool ramp_ok = line_ok || ray_ok;

  const double best = st.best_cost, best_m = st.best_m;
  fit.rms_saturated = std::sqrt(std::max(0.0, best) / n);
  fit.tau_max = best_m;
  // The clamp shows only where |tau| crosses tau_max in both directions of the torque: held on
  // one side it is a constant torque, which a ramp's early part also is.
  const int over = st.over, over_pos = st.over_pos, over_neg = st.over_neg;
  const bool sat_ok = best_m > p_.abs_tolerance && over >= p_.saturation_min_fraction * n;
  const double side_min = 0.25 * p_.saturation_min_fraction * n;
  const bool sat_shape = over_pos >= side_min && over_neg >= side_min;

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
  // The ramp: the free line (2 parameters) or the ray from the detection (1), whichever scores.
  const double s_line = line_ok ? bic(fit.rms_ramp, 2) : INFINITY;
  const double s_ray = ray_ok ? bic(rms_ray, 1) : INFINITY;
  const double s_ramp = std::min(s_line, s_ray);
  // The parameters are the winner's (the ray's slope is known better: a ramp seen from its
  // start keeps the ray unless the free line is clearly likelier).
  if (ray_ok && s_ray <= s_line) {
    fit.rms_ramp = rms_ray;
    fit.slope = g_ray;
    fit.ramp_start = t_detection_[joint];
  }
  const double s_sat = sat_ok ? bic(fit.rms_saturated, 1) : INFINITY;
  fit.bic_free = s_free;
  fit.bic_ramp = s_ramp;
  fit.bic_saturated = s_sat;

  // Locked: the encoder barely moves over the whole window while the command varies.
  fit.travel = st.q_max - st.q_min;
  // A joint moving at its detection that then stays still has stopped dead: a free-swinging or
  // ramp joint (no actuator torque at first) coasts on its momentum against friction instead.
  const bool stopped_dead = std::abs(speed_before_stop_[joint]) >= p_.locked_onset_speed[joint] ||
                            stopped_fast_[joint];
  const double travel_limit = p_.locked_max_travel[joint];
  // (The velocity estimate lags a sudden stop: a joint that stopped dead is judged by its
  // encoder alone.)
  const bool still = fit.window_s + 1e-9 >= (stopped_dead ? p_.min_window_s : p_.locked_min_window_s) &&
                     fit.travel <= travel_limit &&
                     (stopped_dead || (max_dq <= p_.locked_max_speed &&
                                       tau_std >= p_.locked_min_tau_std));
  // Held against creep (see the header): a free, ramp or saturated joint taking that torque
  // would have crept off; the encoder says it did not.
  fit.creep = st.creep_range;
  const bool held = p_.locked_creep_travels > 0 && fit.travel <= travel_limit &&
                    st.creep_range >= p_.locked_creep_travels * travel_limit;
  const double best_bic = std::min({s_free, s_ramp, s_sat});
  const double best_rms = best_bic == s_free ? fit.rms_free
                          : best_bic == s_ramp ? fit.rms_ramp
                                               : fit.rms_saturated;

  // Candidates: log-weights relative to free-swinging, -(BIC - BIC_free) / 2, normalized in log
  // space (a resolved ramp over a long window is exp(1000) times likelier). The slope's standard
  // error is widened by the effective sample size (the residuals are correlated).
  constexpr double kOut = -INFINITY;
  ClassProbabilities lw;
  lw.fill(kOut);
  auto rel = [&](double s) { return std::isfinite(s) ? -(s - s_free) / 2.0 : kOut; };
  double l_ramp = rel(s_ramp);
  if (!ramp_ok) {
    // Not resolved: as likely as the data allow a ramp of |slope| >= ramp_min_slope to be.
    // Judged on the ray (a ramp from the detection on); its error widened like the line's.
    const double se_r = std::isfinite(se_ray) ? se_ray * std::sqrt(n / n_eff) : INFINITY;
    const bool excluded =
        std::isfinite(se_r) && std::abs(g_ray) + p_.ramp_exclusion_z * se_r < p_.ramp_min_slope;
    const double gap = std::max(0.0, p_.ramp_min_slope - std::abs(g_ray));
    const double z = std::isfinite(se_r) && se_r > 0 ? gap / se_r : 0.0;
    l_ramp = excluded || !starts_near_zero ? kOut : -0.5 * z * z;
  }
  // A saturation seen on one side only is a constant torque, which a resolved ramp's stretch
  // also is: it stays possible but does not lead that ramp.
  double l_sat = rel(s_sat);
  if (!sat_shape && ramp_ok) l_sat = std::min(l_sat, l_ramp);
  const double l_best = std::max({0.0, l_ramp, l_sat});
  lw[static_cast<int>(FaultClass::kFreeSwinging)] = 0.0;
  lw[static_cast<int>(FaultClass::kRamp)] = l_ramp;
  lw[static_cast<int>(FaultClass::kSaturated)] = l_sat;
  if ((still && stopped_dead) || held) {
    // Only a lock stops a moving joint dead, or holds one still against a torque friction
    // would yield to.
    lw.fill(kOut);
    lw[static_cast<int>(FaultClass::kLocked)] = 0.0;
  } else if (still && fit.rms_free > fit.tolerance) {
    // A still joint that takes more torque than its noise: a lock (it takes the torque the
    // moving links exert), or a stalled joint with a torque model. As likely as the best of
    // those. (One that takes none is explained by free-swinging, the more cautious class.)
    lw[static_cast<int>(FaultClass::kLocked)] = l_best;
  } else if (best_rms > fit.tolerance && fit.window_s + 1e-9 >= p_.locked_min_window_s) {
    // (A short window that nothing fits is a transient: the models compete on.)
    lw.fill(kOut);
    lw[static_cast<int>(FaultClass::kUnknown)] = 0.0;
  }
  const double l_max = *std::max_element(lw.begin(), lw.end());
  double total = 0;
  for (double& x : lw) {
    x = x > kOut ? std::exp(x - l_max) : 0.0;
    total += x;
  }
  FaultClass top = FaultClass::kFreeSwinging;
  for (FaultClass c : {FaultClass::kFreeSwinging, FaultClass::kLocked, FaultClass::kRamp,
                       FaultClass::kSaturated, FaultClass::kUnknown}) {
    const int i = static_cast<int>(c);
    fit.candidates[i] = lw[i] / total;
    const double pt = fit.candidates[static_cast<int>(top)];
    if (fit.candidates[i] > pt * (1 + 1e-9) ||
        (fit.candidates[i] >= pt * (1 - 1e-9) && tie_rank(c) > tie_rank(top))) {
      top = c;
    }
  }
  fit.cls = top;
  fit.confidence = fit.candidates[static_cast<int>(top)];
  if (fit.cls != FaultClass::kRamp) fit.slope = fit.ramp_start = 0.0;
  if (fit.cls != FaultClass::kSaturated) fit.tau_max = 0.0;
  refine(joint, fit);
  return fit;
}

void Classifier::refine(int joint, ClassFit& fit) const {
  const double c = friction_scale_[joint];
  if (c == 0.0 || (fit.cls != FaultClass::kRamp && fit.cls != FaultClass::kSaturated)) return;
  const Ring& r = ring_[joint];
  const int n = r.size;
  auto at = [&](const std::vector<double>& v, int j) { return v[(r.head + j) % capacity_]; };
  // The observer's own friction model (smoothed Coulomb): what the plant's extra friction adds
  // to, also on a creeping joint (the dead-banded model_friction holds a still joint's at 0).
  auto act = [&](int j) { return at(r.act, j) + c * smoothed_friction(joint, at(r.dq, j)); };
  if (fit.cls == FaultClass::kRamp) {
    // The same model as the decision's: the ray from the detection, or the free line.
    const double td = t_detection_[joint];
    const bool ray = fit.ramp_start == td;
    double su = 0, sa = 0, suu = 0, sua = 0;
    for (int j = 0; j < n; ++j) {
      const double u = at(r.t, j) - td, a = act(j);
      su += u, sa += a, suu += u * u, sua += u * a;
    }
    const double den = ray ? suu : suu - su * su / n;
    if (den > 0) fit.slope = ray ? sua / den : (sua - su * sa / n) / den;
    return;
  }
  // The clamp level again, over the samples above it: two passes from the decision's level.
  double m = fit.tau_max;
  for (int pass = 0; pass < 2; ++pass) {
    double up = 0, s_up = 0;
    for (int j = 0; j < n; ++j) {
      const double tau = at(r.tau, j);
      if (std::abs(tau) > m) up += 1, s_up += std::copysign(1.0, tau) * act(j);
    }
    if (!(up > 0) || !(s_up > 0)) return;
    m = s_up / up;
  }
  fit.tau_max = m;
}

}  // namespace rfdi
