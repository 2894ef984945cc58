#include "common/sim/evaluator.h"

#include <algorithm>
#include <cmath>

namespace rfdi {

Evaluator::Evaluator(const SystemParams& p)
    : p_(p),
      n_(p.plant.q0.size()),
      faults_(p.plant.faults),
      ident_of_joint_(n_, -1),
      sum_track2_(Vec::Zero(n_)) {}

void Evaluator::add_fault(const FaultSpec& f) {
  faults_.push_back(f);
  for (auto& r : ident_) {
    if (f.onset_s > r.from) r.to = std::min(r.to, f.onset_s);
  }
}

void Evaluator::add(const JointSample& s, const PlantTruth& truth, const Reference& ref,
                    const DetectorResult& det, const Signature& sig,
                    const std::vector<Response>& responses,
                    const AccommodationCommand& in_force) {
  for (int i = 0; i < n_; ++i) {
    sum_track2_[i] += (truth.q[i] - ref.q[i]) * (truth.q[i] - ref.q[i]);
    if (!det.new_detection[i]) continue;
    // The latest onset on this joint at or before the detection.
    double onset = -1;
    for (const auto& f : faults_) {
      if (f.joint == i && f.onset_s <= s.t + 1e-12) onset = std::max(onset, f.onset_s);
    }
    DetectionRecord d;
    d.joint = i;
    d.t = s.t;
    d.false_alarm = onset < 0;
    d.delay_ms = d.false_alarm ? 0.0 : (s.t - onset) * 1e3;
    detections_.push_back(d);
    if (d.false_alarm) continue;
    // Identification window: detection + 1 s to the next fault onset or the end.
    IdentificationRecord r;
    r.joint = i;
    r.from = s.t + 1.0;
    r.to = p_.duration_s;
    for (const auto& f : faults_) {
      if (f.onset_s > r.from) r.to = std::min(r.to, f.onset_s);
    }
    ident_of_joint_[i] = static_cast<int>(ident_.size());
    ident_.push_back(r);
  }
  if (sig.active) {
    for (int i = 0; i < n_; ++i) {
      if (ident_of_joint_[i] < 0) continue;
      auto& r = ident_[ident_of_joint_[i]];
      if (s.t < r.from - 1e-9 || s.t >= r.to - 1e-9) continue;
      const double e = sig.zeta_tau[i] - truth.zeta[i];
      r.sum_err2 += e * e;
      r.sum_fault2 += truth.zeta[i] * truth.zeta[i];
      ++r.samples;
    }
  }
  // Responses that came into force.
  while (responses_seen_ < responses.size()) {
    const Response& r = responses[responses_seen_];
    if (r.applied) {
      if (!outcomes_.empty()) outcomes_.back().end = r.apply_step * p_.dt;
      ResponseOutcome o;
      o.response_index = static_cast<int>(responses_seen_);
      o.t_apply = r.apply_step * p_.dt;
      o.end = p_.duration_s;
      o.sum_track2 = Vec::Zero(n_);
      o.healthy_samples.fill(0);
      outcomes_.push_back(o);
    }
    ++responses_seen_;
  }
  if (!outcomes_.empty() && s.t >= outcomes_.back().t_apply) {
    ResponseOutcome& o = outcomes_.back();
    o.stops = in_force.stop;
    for (int i = 0; i < n_; ++i) {
      // Healthy: tracking and fault-free when the response came into force; scored until a
      // fault of its own.
      if (o.samples == 0) {
        o.healthy[i] = in_force.joint[i] == JointAction::kTrack && !truth.fault_active[i];
      }
      if (o.healthy[i] && !truth.fault_active[i]) {
        o.sum_track2[i] += (truth.q[i] - ref.q[i]) * (truth.q[i] - ref.q[i]);
        ++o.healthy_samples[i];
      }
    }
    ++o.samples;
    if (o.stops && o.time_to_rest < 0 && truth.dq.cwiseAbs().maxCoeff() < 0.01) {
      o.time_to_rest = s.t - o.t_apply;
    }
  }
  ++samples_;
}

Vec Evaluator::tracking_rms() const {
  Vec r(n_);
  for (int i = 0; i < n_; ++i) r[i] = samples_ ? std::sqrt(sum_track2_[i] / samples_) : 0.0;
  return r;
}

}  // namespace rfdi
