// rfdi-supervisor: the supervisor of common/supervise (classification, response table, alerts)
// on DDS. Joins rfdi/plant/state, rfdi/detector/residual and rfdi/identifier/signature by step;
// publishes every diagnosis, alert and accommodation command as events (reliable,
// transient-local), and rfdi/supervisor/status after each step it has processed. Operators
// acknowledge alerts on rfdi/operator/ack; the alert is republished acknowledged.
// It watches (PeerWatch) the heartbeats of the plant, controller, detector, identifier and
// recorder and the state stream's deadline: a service that stops answering raises a critical
// alert and a safe stop in every mode (the recorder: a warning), and an info alert when it
// answers again. Every stream is taken from its owner's participant only, at plausible steps, and
// joined by step (StepJoin): after a gap the supervisor goes on from the first complete step past
// it.
#include <algorithm>

#include "common/sim/simulation.h"
#include "idl/rfdiPubSubTypes.h"
#include "services/common/peers.h"
#include "services/common/service.h"

namespace rfdi {
namespace {

namespace fdds = eprosima::fastdds::dds;
using dds::Clock;

// How often the watched services' processes are looked up in the process table.
constexpr std::chrono::nanoseconds kPidCheckPeriod = std::chrono::milliseconds(5);

const std::vector<std::string> kWatched = {dds::service::kPlant, dds::service::kController,
                                           dds::service::kDetector, dds::service::kIdentifier,
                                           dds::service::kRecorder};

class SupervisorService : public Service {
 public:
  SupervisorService(const SystemParams& p, std::shared_ptr<spdlog::logger> log)
      : p_(p),
        log_(std::move(log)),
        bounds_(wire_bounds(p)),
        node_("rfdi-supervisor", p.dds_domain, p.dds_profile_file, estimator_dispatch(),
              security_of(p, dds::service::kSupervisor)),
        model_(make_estimator_model(p)),
        supervisor_(*model_, p.supervisor),
        n_(model_->dof()),
        realtime_(p.mode == RunMode::kRealtime),
        timeout_(lost_after(p)),
        join_(run_pace(p)),
        state_r_(node_.reader<msg::JointStatePubSubType>(dds::topic::kState, input_stream_reader(p, dds::profile::kStateWatchReader))),
        residual_r_(node_.reader<msg::ResidualPubSubType>(dds::topic::kResidual, input_stream_reader(p))),
        signature_r_(node_.reader<msg::FaultSignaturePubSubType>(dds::topic::kSignature, input_stream_reader(p))),
        ack_r_(node_.reader<msg::AlertAckPubSubType>(dds::topic::kAck, dds::profile::kEventReader)),
        diagnosis_w_(node_.writer<msg::FaultDiagnosisPubSubType>(dds::topic::kDiagnosis, dds::profile::kEventWriter)),
        accommodation_w_(node_.writer<msg::AccommodationCommandPubSubType>(dds::topic::kAccommodation, dds::profile::kEventWriter)),
        alert_w_(node_.writer<msg::AlertPubSubType>(dds::topic::kAlert, dds::profile::kEventWriter)),
        status_w_(node_.writer<msg::SupervisorStatusPubSubType>(dds::topic::kStatus, dds::profile::kStreamWriter)),
        health_(node_, dds::service::kSupervisor, heartbeat_period(p),
                p.streaming_heartbeat_period_s),
        peers_(node_, timeout_, bounds_),
        state_rejects_(*log_, dds::topic::kState),
        residual_rejects_(*log_, dds::topic::kResidual),
        signature_rejects_(*log_, dds::topic::kSignature),
        ack_rejects_(*log_, dds::topic::kAck),
        health_rejects_(*log_, dds::topic::kHealth) {
    events_.reserve(64);
  }

  void stop() override { node_.stop(); }

  int run() override {
    node_.enable();
    node_.run([&] {
      const auto now = Clock::now();
      // Its own stall is not the plant's silence either.
      last_state_at_ += peers_.update(now, [&](const std::string& why) { health_rejects_.reject(-1, why); });
      refer_to_plant(join_, peers_);
      drain_inputs();
      process();
      watch(now);
      if (health_.beat().state() == msg::STARTING && dds::Node::matched(state_r_) >= 1 &&
          dds::Node::matched(residual_r_) >= 1 && dds::Node::matched(signature_r_) >= 1 &&
          (realtime_ || dds::Node::matched(status_w_) >= dds::readers::kStatus)) {
        health_.beat().state(msg::READY);
        log_->info("ready");
      }
      auto& b = health_.beat();
      b.last_step(join_.last());
      b.steps(steps_);
      b.rejected(state_rejects_.count() + residual_rejects_.count() + signature_rejects_.count() +
                 ack_rejects_.count() + health_rejects_.count());
      health_.tick(now);
      // Woken by every sample in both modes; when none comes (the plant gone), still often enough
      // for the process-table check's period.
      return std::min<std::chrono::nanoseconds>({health_.until_due(now), timeout_ / 4, kPidCheckPeriod});
    });
    return 0;
  }

 private:
  void drain_inputs() {
    auto& watch = peers_.watch();
    const int states = take_step<0>(state_r_, state_msg_, state_tmp_, join_, watch, dds::service::kPlant, state_rejects_,
                 [&](const msg::JointState& m, JointSample& x) { return dds::from_msg(m, bounds_, x); });
    if (states > 0) last_state_at_ = Clock::now();
    take_step<1>(residual_r_, residual_msg_, residual_tmp_, join_, watch, dds::service::kDetector,
                 residual_rejects_,
                 [&](const msg::Residual& m, DetectorResult& x) { return dds::from_msg(m, bounds_, x); });
    take_step<2>(signature_r_, signature_msg_, signature_tmp_, join_, watch, dds::service::kIdentifier,
                 signature_rejects_, [&](const msg::FaultSignature& m, Signature& x) {
                   IdentifierMethod method;
                   return dds::from_msg(m, bounds_, x, method);
                 });
    dds::drain(ack_r_, ack_msg_, [&](const msg::AlertAck& m) { on_ack(m); });
  }

  void process() {
    for (int64_t k = join_.next(); k >= 0; k = join_.next()) {
      if (join_.last() >= 0 && k != join_.last() + 1) {
        log_->warn("skipped to step {} (steps {}..{} incomplete)", k, join_.last() + 1, k - 1);
      }
      const SupervisorStep& out =
          supervisor_.step(join_.get<0>(k), join_.get<1>(k), join_.get<2>(k));
      publish(out, k);
      join_.done(k);
      ++steps_;
      const dds::SupervisorProgress progress{k, static_cast<uint32_t>(supervisor_.diagnoses().size()),
                                             static_cast<uint32_t>(supervisor_.alerts().size()),
                                             commands_};
      msg::SupervisorStatus st;
      dds::to_msg(progress, st);
      status_w_->write(&st);
      if (health_.beat().state() == msg::READY) health_.beat().state(msg::RUNNING);
      if (k == p_.steps - 1) health_.beat().state(msg::FINISHED);
    }
  }

  // Publishes what the last step (or service_lost) produced: diagnoses, alerts, the command.
  void publish(const SupervisorStep& out, int64_t k) {
    const auto& diags = supervisor_.diagnoses();
    for (size_t i = diags.size() - static_cast<size_t>(out.new_diagnoses); i < diags.size(); ++i) {
      msg::FaultDiagnosis m;
      dds::to_msg(diags[i], static_cast<uint32_t>(i), m);
      if (!diagnosis_w_->write(&m)) log_->error("diagnosis {} could not be published", i);
    }
    const auto& alerts = supervisor_.alerts();
    for (size_t i = alerts.size() - static_cast<size_t>(out.new_alerts); i < alerts.size(); ++i) {
      dds::AlertEvent e;
      e.alert = alerts[i];
      if (e.alert.response_index >= 0) e.response = supervisor_.responses()[e.alert.response_index];
      e.source = dds::service::kSupervisor;
      events_.push_back(e);
      write_alert(e);
      const auto level = e.alert.severity == Severity::kCritical  ? spdlog::level::critical
                         : e.alert.severity == Severity::kWarning ? spdlog::level::warn
                                                                  : spdlog::level::info;
      log_->log(level, "alert {} ({}) at t = {:.3f} s: {}", e.alert.id,
                severity_name(e.alert.severity), e.alert.t, e.alert.text);
    }
    if (out.command) {
      dds::AccommodationEvent e;
      e.seq = ++commands_;
      e.decided_step = k;
      e.cmd = *out.command;
      e.reason = alerts.empty() ? std::string() : alerts.back().text;
      msg::AccommodationCommand m;
      dds::to_msg(e, n_, m);
      if (!accommodation_w_->write(&m)) log_->error("command #{} could not be published", e.seq);
    }
  }

  void write_alert(const dds::AlertEvent& e) {
    msg::Alert m;
    dds::to_msg(e, m);
    if (!alert_w_->write(&m)) log_->error("alert {} could not be published", e.alert.id);
  }

  void on_ack(const msg::AlertAck& m) {
    dds::AckEvent a;
    const std::string why = dds::from_msg(m, bounds_, a);
    if (!why.empty()) return ack_rejects_.reject(-1, why);
    const std::string who = a.who;
    if (!supervisor_.acknowledge(a.id)) {
      if (a.id > dds::kControllerAlertBase) return;  // the controller's or the plant's own alert
      return ack_rejects_.reject(-1, "acknowledgement of unknown alert " + std::to_string(a.id));
    }
    for (auto& e : events_) {
      if (e.alert.id != a.id || e.alert.acknowledged) continue;
      e.alert.acknowledged = true;
      e.acknowledged_by = who.empty() ? "operator" : who;
      write_alert(e);
      log_->info("alert {} acknowledged by {}", a.id, e.acknowledged_by);
    }
  }

  // A watched service lost during a run (PeerWatch), or the state stream past its deadline
  // (realtime): once per loss; a lost service that answers again is announced too.
  void watch(Clock::time_point now) {
    std::vector<dds::PeerWatch::Event> events;
    auto& watch = peers_.watch();
    watch.take_events(events);
    const int64_t last = join_.last();
    const bool running = last >= 0 && last < p_.steps - 1;
    if (running) {
      const bool check_pids = now - last_pid_check_ >= kPidCheckPeriod;
      if (check_pids) last_pid_check_ = now;
      watch.watch(kWatched, now, check_pids, events);
      // The state stream's deadline (dds.service_timeout_ms, timed here rather than by a DDS
      // deadline so that a stall of this process is not held against the plant).
      if (realtime_ && last_state_at_ != Clock::time_point{} && now - last_state_at_ > timeout_ &&
          (watch.heard_since(last_state_at_ + timeout_ / 2) ||
           now - last_state_at_ > dds::PeerWatch::kSharedSilenceLimit) &&
          watch.declare_lost(dds::service::kPlant)) {
        events.push_back({dds::PeerWatch::Event::kLost, dds::service::kPlant,
                          fmt::format("no state for {:.0f} ms",
                                      std::chrono::duration<double, std::milli>(now - last_state_at_).count())});
      }
    }
    for (const auto& e : events) {
      const double t = std::max<int64_t>(last, 0) * p_.dt;
      if (e.kind == dds::PeerWatch::Event::kRestarted) {
        log_->warn("{} restarted: {}", e.name, e.why);
      } else if (e.kind == dds::PeerWatch::Event::kRecovered) {
        publish(supervisor_.service_recovered(e.name, e.why, last, t), last);
      } else {
        publish(supervisor_.service_lost(e.name, e.why, last, t), last);
      }
    }
  }

  const SystemParams p_;
  std::shared_ptr<spdlog::logger> log_;
  dds::WireBounds bounds_;
  dds::Node node_;
  std::unique_ptr<RobotModel> model_;
  Supervisor supervisor_;
  int n_;
  bool realtime_;
  std::chrono::nanoseconds timeout_;
  StepJoin<JointSample, DetectorResult, Signature> join_;
  fdds::DataReader* state_r_;
  fdds::DataReader* residual_r_;
  fdds::DataReader* signature_r_;
  fdds::DataReader* ack_r_;
  fdds::DataWriter* diagnosis_w_;
  fdds::DataWriter* accommodation_w_;
  fdds::DataWriter* alert_w_;
  fdds::DataWriter* status_w_;
  dds::HealthWriter health_;
  dds::HealthMonitor peers_;
  RejectLog state_rejects_, residual_rejects_, signature_rejects_, ack_rejects_, health_rejects_;
  msg::JointState state_msg_;
  msg::Residual residual_msg_;
  msg::FaultSignature signature_msg_;
  msg::AlertAck ack_msg_;
  JointSample state_tmp_;
  DetectorResult residual_tmp_;
  Signature signature_tmp_;
  std::vector<dds::AlertEvent> events_;
  uint32_t commands_ = 0;
  Clock::time_point last_state_at_{}, last_pid_check_{};
  uint64_t steps_ = 0;
};

}  // namespace
}  // namespace rfdi

int main(int argc, char** argv) {
  return rfdi::service_main(argc, argv, rfdi::dds::service::kSupervisor, {},
                            [](const rfdi::SystemParams& p, auto log, CLI::App&) {
                              return std::make_unique<rfdi::SupervisorService>(p, log);
                            });
}
