#include "common/fdi/identifier.h"

#include <Eigen/Cholesky>
#include <stdexcept>

namespace rfdi {

std::string_view identifier_method_name(IdentifierMethod m) {
  return m == IdentifierMethod::kSeedObserver ? "seed_observer" : "momentum_observer";
}

namespace {

class SeedObserver final : public Identifier {
 public:
  SeedObserver(const RobotModel& model, const IdentifierParams& p)
      : model_(model), p_(p), n_(model.dof()) {
    if (p_.k0.size() != n_ || p_.k1.size() != n_) {
      throw std::invalid_argument("identifier: k0 and k1 need one value per joint");
    }
    out_.zeta_hat = out_.zeta_tau = out_.e = Vec::Zero(n_);
  }

  void start(const JointSample& s) override {
    if (started_) return;
    started_ = true;
    fresh_ = true;
    dq_hat_ = s.dq;             // eq. (9) at T_f
    e0_ = Vec::Zero(n_);        // e(T_f) = 0
    i1_ = i2_ = Vec::Zero(n_);
    out_.zeta_hat.setZero();
    out_.e.setZero();
  }

  const Signature& step(const JointSample& s) override {
    out_.k = s.k;
    out_.active = started_;
    if (!started_) return out_;
    Mat M;
    model_.mass_matrix(s.q, M);
    if (!fresh_) {
      // Integrate over [k-1, k] with what was known at k-1 (eqs. 9, 11, 14).
      Vec tau_bar = llt_prev_.solve(s.tau_applied);
      dq_hat_ += p_.dt * (tau_bar - n_bar_prev_ - out_.zeta_hat);
      for (int i = 0; i < n_; ++i) {
        i1_[i] += p_.dt * (p_.k0[i] + 1.0) * out_.e[i];
        i2_[i] += p_.dt * p_.k1[i] * sgn(out_.e[i]);
      }
    }
    fresh_ = false;
    out_.e = dq_hat_ - s.dq;  // eq. (8)
    for (int i = 0; i < n_; ++i) {
      out_.zeta_hat[i] = i1_[i] + i2_[i] + (p_.k0[i] + 1.0) * (out_.e[i] - e0_[i]);  // eq. (14)
    }
    out_.zeta_tau.noalias() = M * out_.zeta_hat;
    Vec N;
    model_.nonlinear_effects(s.q, s.dq, N);
    llt_prev_.compute(M);
    n_bar_prev_ = llt_prev_.solve(N);  // eq. (2)
    return out_;
  }

  [[nodiscard]] bool started() const override { return started_; }
  [[nodiscard]] IdentifierMethod method() const override {
    return IdentifierMethod::kSeedObserver;
  }

 private:
  const RobotModel& model_;
  IdentifierParams p_;
  int n_;
  bool started_ = false, fresh_ = false;
  Vec dq_hat_, e0_, i1_, i2_, n_bar_prev_;
  Eigen::LLT<Mat> llt_prev_{kMaxJoints};
  Signature out_;
};

class MomentumObserver final : public Identifier {
 public:
  MomentumObserver(const RobotModel& model, const IdentifierParams& p)
      : model_(model), p_(p), n_(model.dof()) {
    if (p_.momentum_gain.size() != n_) {
      throw std::invalid_argument("identifier: momentum_gain needs one value per joint");
    }
    out_.zeta_hat = out_.zeta_tau = out_.e = Vec::Zero(n_);
  }

  void start(const JointSample& s) override {
    if (started_) return;
    started_ = true;
    fresh_ = true;
    Mat M;
    model_.mass_matrix(s.q, M);
    p0_.noalias() = M * s.dq;
    integral_ = Vec::Zero(n_);
    out_.zeta_tau.setZero();
  }

  const Signature& step(const JointSample& s) override {
    out_.k = s.k;
    out_.active = started_;
    if (!started_) return out_;
    if (!fresh_) integral_ += p_.dt * (s.tau_applied + drift_prev_ - out_.zeta_tau);
    fresh_ = false;
    Mat M, C;
    model_.mass_matrix(s.q, M);
    Vec p;
    p.noalias() = M * s.dq;
    for (int i = 0; i < n_; ++i) {
      out_.zeta_tau[i] = p_.momentum_gain[i] * (integral_[i] - (p[i] - p0_[i]));
    }
    out_.zeta_hat = M.llt().solve(out_.zeta_tau);
    // C^T q' - F(q') - g at this sample, for the next step's integral.
    Vec f, g;
    model_.coriolis_matrix(s.q, s.dq, C);
    model_.friction(s.dq, f);
    model_.gravity(s.q, g);
    drift_prev_.noalias() = C.transpose() * s.dq;
    drift_prev_ -= f + g;
    return out_;
  }

  [[nodiscard]] bool started() const override { return started_; }
  [[nodiscard]] IdentifierMethod method() const override {
    return IdentifierMethod::kMomentumObserver;
  }

 private:
  const RobotModel& model_;
  IdentifierParams p_;
  int n_;
  bool started_ = false, fresh_ = false;
  Vec p0_, integral_, drift_prev_;
  Signature out_;
};

}  // namespace

std::unique_ptr<Identifier> make_identifier(const RobotModel& model, const IdentifierParams& p) {
  if (p.method == IdentifierMethod::kSeedObserver) return std::make_unique<SeedObserver>(model, p);
  return std::make_unique<MomentumObserver>(model, p);
}

IdentifierStage::IdentifierStage(const RobotModel& model, IdentifierParams params, bool always_on)
    : model_(model), p_(std::move(params)), always_on_(always_on), id_(make_identifier(model_, p_)) {}

const Signature& IdentifierStage::step(const JointSample& s, const DetectorResult& det) {
  started_now_ = false;
  if (last_k_ >= 0 && s.k != last_k_ + 1) {
    ++gaps_;
    if (id_->started()) {
      id_ = make_identifier(model_, p_);  // allocates: only after a gap, never in a normal run
      id_->start(s);
      started_now_ = true;
    }
  }
  last_k_ = s.k;
  if (!id_->started()) {
    bool any = always_on_;
    for (int i = 0; i < model_.dof() && !any; ++i) any = det.new_detection[i] || det.detected[i];
    if (any) {
      id_->start(s);
      started_now_ = true;
    }
  }
  return id_->step(s);
}

}  // namespace rfdi
