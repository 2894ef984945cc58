// rfdi-detector: the prediction-error residual and dead-zone thresholds (common/fdi/detector.h,
// seed eqs. 28-29) on DDS. Reads rfdi/plant/state; publishes rfdi/detector/residual every step
// and an rfdi/detector/detection event per detected joint. States are taken from the plant's
// participant only, at plausible steps (StepJoin); after a gap the detector's filter starts again
// from the first state past it (Detector).
#include "common/sim/simulation.h"
#include "idl/rfdiPubSubTypes.h"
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
        bounds_(wire_bounds(p)),
        node_("rfdi-detector", p.dds_domain, p.dds_profile_file, estimator_dispatch(),
              security_of(p, dds::service::kDetector)),
        model_(make_estimator_model(p)),
        detector_(*model_, p.detector),
        n_(model_->dof()),
        join_(run_pace(p)),
        state_r_(node_.reader<msg::JointStatePubSubType>(dds::topic::kState, input_stream_reader(p))),
        residual_w_(node_.writer<msg::ResidualPubSubType>(dds::topic::kResidual, dds::profile::kStreamWriter)),
        detection_w_(node_.writer<msg::FaultDetectionPubSubType>(dds::topic::kDetection, dds::profile::kEventWriter)),
        health_(node_, dds::service::kDetector, heartbeat_period(p),
                p.streaming_heartbeat_period_s),
        peers_(node_, lost_after(p), bounds_),
        rejects_(*log_, dds::topic::kState),
        health_rejects_(*log_, dds::topic::kHealth) {}

  void stop() override { node_.stop(); }

  int run() override {
    node_.enable();
    node_.run([&] {
      const auto now = Clock::now();
      peers_.update(now, [&](const std::string& why) { health_rejects_.reject(-1, why); });
      refer_to_plant(join_, peers_);
      take_step<0>(state_r_, state_msg_, sample_, join_, peers_.watch(), dds::service::kPlant,
                   rejects_,
                   [&](const msg::JointState& m, JointSample& s) { return dds::from_msg(m, bounds_, s); });
      for (int64_t k = join_.next(); k >= 0; k = join_.next()) on_state(k);
      if (health_.beat().state() == msg::STARTING && dds::Node::matched(state_r_) >= 1 &&
          dds::Node::matched(residual_w_) >= dds::readers::kResidual) {
        health_.beat().state(msg::READY);
        log_->info("ready");
      }
      auto& b = health_.beat();
      b.last_step(join_.last());
      b.steps(steps_);
      b.rejected(rejects_.count() + health_rejects_.count());
      health_.tick(now);
      return health_.until_due(now);
    });
    return 0;
  }

 private:
  void on_state(int64_t k) {
    if (join_.last() >= 0 && k != join_.last() + 1) {
      log_->warn("state jumped from step {} to {}: the residual filter starts again", join_.last(), k);
    }
    const JointSample& s = join_.get<0>(k);
    const DetectorResult& r = detector_.step(s);
    join_.done(k);
    ++steps_;
    if (health_.beat().state() == msg::READY) health_.beat().state(msg::RUNNING);
    dds::to_msg(r, p_.detector.mu, residual_msg_);
    residual_w_->write(&residual_msg_);
    health_.streamed(dds::Clock::now());  // the supervisor reads it: a sign of life
    for (int i = 0; i < n_; ++i) {
      if (!r.new_detection[i]) continue;
      dds::DetectionEvent e{i, s.k, s.t, r.dead_zone[i], p_.detector.mu[i]};
      msg::FaultDetection d;
      dds::to_msg(e, d);
      detection_w_->write(&d);
      log_->warn("fault detected on joint {} at t = {:.3f} s (step {}): |eps| = {:.4f} N*m > mu = {:.4f}",
                 i + 1, s.t, s.k, r.dead_zone[i], p_.detector.mu[i]);
    }
    if (k == p_.steps - 1) health_.beat().state(msg::FINISHED);
  }

  const SystemParams p_;
  std::shared_ptr<spdlog::logger> log_;
  dds::WireBounds bounds_;
  dds::Node node_;
  std::unique_ptr<RobotModel> model_;
  Detector detector_;
  int n_;
  StepJoin<JointSample> join_;
  fdds::DataReader* state_r_;
  fdds::DataWriter* residual_w_;
  fdds::DataWriter* detection_w_;
  dds::HealthWriter health_;
  dds::HealthMonitor peers_;
  RejectLog rejects_, health_rejects_;
  msg::JointState state_msg_;
  msg::Residual residual_msg_;
  JointSample sample_;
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
