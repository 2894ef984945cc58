// rfdi-detector: the prediction-error residual and dead-zone thresholds (common/fdi/detector.h,
// seed eqs. 28-29) on DDS. Reads rfdi/plant/state; publishes rfdi/detector/residual every step
// and an rfdi/detector/detection event per detected joint.
#include "common/dds/health.h"
#include "common/dds/names.h"
#include "common/dds/translate.h"
#include "common/sim/simulation.h"
#include "idl/rfdiPubSubTypes.h"
#include "services/common/log.h"
#include "services/common/peers.h"
#include "services/common/service.h"

namespace rfdi {
namespace {

namespace fdds = eprosima::fastdds::dds;
using dds::Clock;

class DetectorService : public Service {
 public:
  DetectorService(const SystemParams& p, std::shared_ptr<spdlog::logger> log)
      : p_(p),
        log_(std::move(log)),
        node_("rfdi-detector", p.dds_domain, p.dds_profile_file, estimator_dispatch(p)),
        model_(make_estimator_model(p)),
        detector_(*model_, p.detector),
        n_(model_->dof()),
        state_r_(node_.reader<msg::JointStatePubSubType>(dds::topic::kState, dds::profile::kStreamReader)),
        residual_w_(node_.writer<msg::ResidualPubSubType>(dds::topic::kResidual, dds::profile::kStreamWriter)),
        detection_w_(node_.writer<msg::FaultDetectionPubSubType>(dds::topic::kDetection, dds::profile::kEventWriter)),
        health_(node_, dds::service::kDetector, p.heartbeat_period_s),
        rejects_(*log_, dds::topic::kState) {}

  void stop() override { node_.stop(); }

  int run() override {
    node_.enable();
    node_.run([&] {
      dds::drain(state_r_, state_msg_, [&](const msg::JointState& m) { on_state(m); });
      const auto now = Clock::now();
      if (health_.beat().state() == msg::STARTING && dds::Node::matched(state_r_) >= 1 &&
          dds::Node::matched(residual_w_) >= dds::readers::kResidual) {
        health_.beat().state(msg::READY);
        log_->info("ready");
      }
      auto& b = health_.beat();
      b.last_step(last_k_);
      b.steps(steps_);
      b.rejected(rejects_.count());
      health_.tick(now);
      return health_.until_due(now);
    });
    return 0;
  }

 private:
  void on_state(const msg::JointState& m) {
    const std::string why = dds::from_msg(m, n_, sample_);
    if (!why.empty()) return rejects_.reject(m.k(), why);
    if (sample_.k <= last_k_) {
      return rejects_.reject(sample_.k, "a step from the past (last " + std::to_string(last_k_) + ")");
    }
    if (last_k_ >= 0 && sample_.k != last_k_ + 1) {
      log_->warn("state jumped from step {} to {}", last_k_, sample_.k);
    }
    last_k_ = sample_.k;
    ++steps_;
    if (health_.beat().state() == msg::READY) health_.beat().state(msg::RUNNING);
    const DetectorResult& r = detector_.step(sample_);
    dds::to_msg(r, p_.detector.mu, residual_msg_);
    residual_w_->write(&residual_msg_);
    for (int i = 0; i < n_; ++i) {
      if (!r.new_detection[i]) continue;
      msg::FaultDetection d;
      d.joint(static_cast<uint16_t>(i + 1));
      d.k(sample_.k);
      d.t(sample_.t);
      d.dead_zone(r.dead_zone[i]);
      d.mu(p_.detector.mu[i]);
      detection_w_->write(&d);
      log_->warn("fault detected on joint {} at t = {:.3f} s (step {}): |eps| = {:.4f} N*m > mu = {:.4f}",
                 i + 1, sample_.t, sample_.k, r.dead_zone[i], p_.detector.mu[i]);
    }
    if (sample_.k == p_.steps - 1) health_.beat().state(msg::FINISHED);
  }

  const SystemParams p_;
  std::shared_ptr<spdlog::logger> log_;
  dds::Node node_;
  std::unique_ptr<RobotModel> model_;
  Detector detector_;
  int n_;
  fdds::DataReader* state_r_;
  fdds::DataWriter* residual_w_;
  fdds::DataWriter* detection_w_;
  dds::HealthWriter health_;
  RejectLog rejects_;
  msg::JointState state_msg_;
  msg::Residual residual_msg_;
  JointSample sample_;
  int64_t last_k_ = -1;
  uint64_t steps_ = 0;
};

}  // namespace
}  // namespace rfdi

int main(int argc, char** argv) {
  return rfdi::service_main(argc, argv, rfdi::dds::service::kDetector, {},
                            [](const rfdi::SystemParams& p, auto log, CLI::App&) {
                              return std::make_unique<rfdi::DetectorService>(p, log);
                            });
}
