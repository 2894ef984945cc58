// rfdi-identifier: the seed's nonlinear observer, eqs. (8)-(14) (or the momentum observer),
// common/fdi/identifier.h, on DDS. Joins rfdi/plant/state and rfdi/detector/residual by step
// (StepJoin), runs the observer by the rule rfdi sim runs it by (IdentifierStage: from T_f, the
// first detection, unless identifier.start is ALWAYS; again after a gap), and
// publishes rfdi/identifier/signature every step (inactive before the start).
#include "common/sim/simulation.h"
#include "idl/rfdiPubSubTypes.h"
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
        bounds_(wire_bounds(p)),
        node_("rfdi-identifier", p.dds_domain, p.dds_profile_file, estimator_dispatch(),
              security_of(p, dds::service::kIdentifier)),
        model_(make_estimator_model(p)),
        stage_(*model_, p.identifier, p.identifier_always_on),
        join_(run_pace(p)),
        state_r_(node_.reader<msg::JointStatePubSubType>(dds::topic::kState, input_stream_reader(p))),
        residual_r_(node_.reader<msg::ResidualPubSubType>(dds::topic::kResidual, input_stream_reader(p))),
        signature_w_(node_.writer<msg::FaultSignaturePubSubType>(dds::topic::kSignature, dds::profile::kStreamWriter)),
        health_(node_, dds::service::kIdentifier, heartbeat_period(p),
                p.streaming_heartbeat_period_s),
        peers_(node_, lost_after(p), bounds_),
        state_rejects_(*log_, dds::topic::kState),
        residual_rejects_(*log_, dds::topic::kResidual),
        health_rejects_(*log_, dds::topic::kHealth) {}

  void stop() override { node_.stop(); }

  int run() override {
    node_.enable();
    node_.run([&] {
      const auto now = Clock::now();
      peers_.update(now, [&](const std::string& why) { health_rejects_.reject(-1, why); });
      refer_to_plant(join_, peers_);
      auto& watch = peers_.watch();
      take_step<0>(state_r_, state_msg_, state_tmp_, join_, watch, dds::service::kPlant, state_rejects_,
                   [&](const msg::JointState& m, JointSample& x) { return dds::from_msg(m, bounds_, x); });
      take_step<1>(residual_r_, residual_msg_, residual_tmp_, join_, watch, dds::service::kDetector,
                   residual_rejects_,
                   [&](const msg::Residual& m, DetectorResult& x) { return dds::from_msg(m, bounds_, x); });
      process();
      if (health_.beat().state() == msg::STARTING && dds::Node::matched(state_r_) >= 1 &&
          dds::Node::matched(residual_r_) >= 1 &&
          dds::Node::matched(signature_w_) >= dds::readers::kSignature) {
        health_.beat().state(msg::READY);
        log_->info("ready");
      }
      auto& b = health_.beat();
      b.last_step(join_.last());
      b.steps(steps_);
      b.rejected(state_rejects_.count() + residual_rejects_.count() + health_rejects_.count());
      health_.tick(now);
      return health_.until_due(now);
    });
    return 0;
  }

 private:
  // Steps every k for which both the state and the residual are here, in order.
  void process() {
    for (int64_t k = join_.next(); k >= 0; k = join_.next()) {
      if (join_.last() >= 0 && k != join_.last() + 1) {
        log_->warn("skipped to step {} (steps {}..{} incomplete)", k, join_.last() + 1, k - 1);
      }
      const JointSample& s = join_.get<0>(k);
      const Signature& sig = stage_.step(s, join_.get<1>(k));
      if (stage_.started_now()) log_->info("observer started at t = {:.3f} s (step {})", s.t, s.k);
      dds::to_msg(sig, stage_.identifier().method(), signature_msg_);
      signature_w_->write(&signature_msg_);
      health_.streamed(dds::Clock::now());  // the supervisor reads it: a sign of life
      join_.done(k);
      ++steps_;
      if (health_.beat().state() == msg::READY) health_.beat().state(msg::RUNNING);
      if (k == p_.steps - 1) health_.beat().state(msg::FINISHED);
    }
  }

  const SystemParams p_;
  std::shared_ptr<spdlog::logger> log_;
  dds::WireBounds bounds_;
  dds::Node node_;
  std::unique_ptr<RobotModel> model_;
  IdentifierStage stage_;
  StepJoin<JointSample, DetectorResult> join_;
  fdds::DataReader* state_r_;
  fdds::DataReader* residual_r_;
  fdds::DataWriter* signature_w_;
  dds::HealthWriter health_;
  dds::HealthMonitor peers_;
  RejectLog state_rejects_, residual_rejects_, health_rejects_;
  msg::JointState state_msg_;
  msg::Residual residual_msg_;
  msg::FaultSignature signature_msg_;
  JointSample state_tmp_;
  DetectorResult residual_tmp_;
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
