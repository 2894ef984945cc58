// rfdi-identifier: the seed's nonlinear observer, eqs. (8)-(14) (or the momentum observer),
// common/fdi/identifier.h, on DDS. Joins rfdi/plant/state and rfdi/detector/residual by step,
// starts the observer at the first detection (T_f) unless identifier.always_on, and publishes
// rfdi/identifier/signature every step (inactive before the start).
#include "common/dds/health.h"
#include "common/dds/names.h"
#include "common/dds/translate.h"
#include "common/sim/simulation.h"
#include "common/util/step_ring.h"
#include "idl/rfdiPubSubTypes.h"
#include "services/common/log.h"
#include "services/common/peers.h"
#include "services/common/service.h"

namespace rfdi {
namespace {

namespace fdds = eprosima::fastdds::dds;
using dds::Clock;

class IdentifierService : public Service {
 public:
  IdentifierService(const SystemParams& p, std::shared_ptr<spdlog::logger> log)
      : p_(p),
        log_(std::move(log)),
        node_("rfdi-identifier", p.dds_domain, p.dds_profile_file, estimator_dispatch(p)),
        model_(make_estimator_model(p)),
        identifier_(make_identifier(*model_, p.identifier)),
        n_(model_->dof()),
        state_r_(node_.reader<msg::JointStatePubSubType>(dds::topic::kState, dds::profile::kStreamReader)),
        residual_r_(node_.reader<msg::ResidualPubSubType>(dds::topic::kResidual, dds::profile::kStreamReader)),
        signature_w_(node_.writer<msg::FaultSignaturePubSubType>(dds::topic::kSignature, dds::profile::kStreamWriter)),
        health_(node_, dds::service::kIdentifier, p.heartbeat_period_s),
        state_rejects_(*log_, dds::topic::kState),
        residual_rejects_(*log_, dds::topic::kResidual) {}

  void stop() override { node_.stop(); }

  int run() override {
    node_.enable();
    node_.run([&] {
      dds::drain(state_r_, state_msg_, [&](const msg::JointState& m) {
        const std::string why = dds::from_msg(m, n_, state_tmp_);
        if (!why.empty()) return state_rejects_.reject(m.k(), why);
        if (state_tmp_.k <= last_k_ || states_.has(state_tmp_.k)) {
          return state_rejects_.reject(state_tmp_.k, "a step from the past or a duplicate");
        }
        states_.put(state_tmp_.k) = state_tmp_;
      });
      dds::drain(residual_r_, residual_msg_, [&](const msg::Residual& m) {
        const std::string why = dds::from_msg(m, n_, residual_tmp_);
        if (!why.empty()) return residual_rejects_.reject(m.k(), why);
        if (residual_tmp_.k <= last_k_ || residuals_.has(residual_tmp_.k)) {
          return residual_rejects_.reject(residual_tmp_.k, "a step from the past or a duplicate");
        }
        residuals_.put(residual_tmp_.k) = residual_tmp_;
      });
      process();
      const auto now = Clock::now();
      if (health_.beat().state() == msg::STARTING && dds::Node::matched(state_r_) >= 1 &&
          dds::Node::matched(residual_r_) >= 1 &&
          dds::Node::matched(signature_w_) >= dds::readers::kSignature) {
        health_.beat().state(msg::READY);
        log_->info("ready");
      }
      auto& b = health_.beat();
      b.last_step(last_k_);
      b.steps(steps_);
      b.rejected(state_rejects_.count() + residual_rejects_.count());
      health_.tick(now);
      return health_.until_due(now);
    });
    return 0;
  }

 private:
  // Steps every k for which both the state and the residual are here, in order.
  void process() {
    for (;;) {
      int64_t k = last_k_ + 1;
      if (!(states_.has(k) && residuals_.has(k))) return;
      const JointSample& s = *states_.get(k);
      const DetectorResult& r = *residuals_.get(k);
      bool any_new = false;
      for (int i = 0; i < n_; ++i) any_new |= r.new_detection[i];
      if (!identifier_->started() && (p_.identifier_always_on || any_new)) {
        identifier_->start(s);
        log_->info("observer started at t = {:.3f} s (step {})", s.t, s.k);
      }
      const Signature& sig = identifier_->step(s);
      dds::to_msg(sig, identifier_->method(), signature_msg_);
      signature_w_->write(&signature_msg_);
      states_.erase(k);
      residuals_.erase(k);
      last_k_ = k;
      ++steps_;
      if (health_.beat().state() == msg::READY) health_.beat().state(msg::RUNNING);
      if (k == p_.steps - 1) health_.beat().state(msg::FINISHED);
    }
  }

  const SystemParams p_;
  std::shared_ptr<spdlog::logger> log_;
  dds::Node node_;
  std::unique_ptr<RobotModel> model_;
  std::unique_ptr<Identifier> identifier_;
  int n_;
  fdds::DataReader* state_r_;
  fdds::DataReader* residual_r_;
  fdds::DataWriter* signature_w_;
  dds::HealthWriter health_;
  RejectLog state_rejects_, residual_rejects_;
  msg::JointState state_msg_;
  msg::Residual residual_msg_;
  msg::FaultSignature signature_msg_;
  JointSample state_tmp_;
  DetectorResult residual_tmp_;
  StepRing<JointSample> states_;
  StepRing<DetectorResult> residuals_;
  int64_t last_k_ = -1;
  uint64_t steps_ = 0;
};

}  // namespace
}  // namespace rfdi

int main(int argc, char** argv) {
  return rfdi::service_main(argc, argv, rfdi::dds::service::kIdentifier, {},
                            [](const rfdi::SystemParams& p, auto log, CLI::App&) {
                              return std::make_unique<rfdi::IdentifierService>(p, log);
                            });
}
