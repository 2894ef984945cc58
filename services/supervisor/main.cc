// rfdi-supervisor: the supervisor of common/supervise (classification, response table, alerts)
// on DDS. Joins rfdi/plant/state, rfdi/detector/residual and rfdi/identifier/signature by step;
// publishes every diagnosis, alert and accommodation command as events (reliable,
// transient-local), and rfdi/supervisor/status after each step it has processed. Operators
// acknowledge alerts on rfdi/operator/ack; the alert is republished acknowledged.
// It watches the heartbeats of the plant, controller, detector and identifier and the state
// stream's deadline: a service that stops answering raises a critical alert and a safe stop.
#include <algorithm>
#include <set>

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

constexpr std::array<const char*, 4> kWatched = {dds::service::kPlant, dds::service::kController,
                                                 dds::service::kDetector, dds::service::kIdentifier};

class SupervisorService : public Service {
 public:
  SupervisorService(const SystemParams& p, std::shared_ptr<spdlog::logger> log)
      : p_(p),
        log_(std::move(log)),
        node_("rfdi-supervisor", p.dds_domain, p.dds_profile_file, estimator_dispatch(p)),
        model_(make_estimator_model(p)),
        supervisor_(*model_, p.supervisor),
        n_(model_->dof()),
        realtime_(p.mode == "realtime"),
        timeout_(lost_after(p)),
        state_r_(node_.reader<msg::JointStatePubSubType>(dds::topic::kState, dds::profile::kStateWatchReader)),
        residual_r_(node_.reader<msg::ResidualPubSubType>(dds::topic::kResidual, dds::profile::kStreamReader)),
        signature_r_(node_.reader<msg::FaultSignaturePubSubType>(dds::topic::kSignature, dds::profile::kStreamReader)),
        ack_r_(node_.reader<msg::AlertAckPubSubType>(dds::topic::kAck, dds::profile::kEventReader)),
        diagnosis_w_(node_.writer<msg::FaultDiagnosisPubSubType>(dds::topic::kDiagnosis, dds::profile::kEventWriter)),
        accommodation_w_(node_.writer<msg::AccommodationCommandPubSubType>(dds::topic::kAccommodation, dds::profile::kEventWriter)),
        alert_w_(node_.writer<msg::AlertPubSubType>(dds::topic::kAlert, dds::profile::kEventWriter)),
        status_w_(node_.writer<msg::SupervisorStatusPubSubType>(dds::topic::kStatus, dds::profile::kStreamWriter)),
        health_(node_, dds::service::kSupervisor, p.heartbeat_period_s),
        peers_(node_),
        state_rejects_(*log_, dds::topic::kState),
        residual_rejects_(*log_, dds::topic::kResidual),
        signature_rejects_(*log_, dds::topic::kSignature),
        ack_rejects_(*log_, dds::topic::kAck) {
    events_.reserve(64);
  }

  void stop() override { node_.stop(); }

  int run() override {
    node_.enable();
    node_.run([&] {
      drain_inputs();
      process();
      const auto now = Clock::now();
      last_state_at_ += peers_.update(now);  // its own stall is not the plant's silence either
      watch(now);
      if (health_.beat().state() == msg::STARTING && dds::Node::matched(state_r_) >= 1 &&
          dds::Node::matched(residual_r_) >= 1 && dds::Node::matched(signature_r_) >= 1 &&
          (realtime_ || dds::Node::matched(status_w_) >= dds::readers::kStatus)) {
        health_.beat().state(msg::READY);
        log_->info("ready");
      }
      auto& b = health_.beat();
      b.last_step(last_k_);
      b.steps(steps_);
      b.rejected(state_rejects_.count() + residual_rejects_.count() + signature_rejects_.count() +
                 ack_rejects_.count());
      health_.tick(now);
      const auto wait = std::min<std::chrono::nanoseconds>(health_.until_due(now), timeout_ / 4);
      peers_.waiting_until(Clock::now() + std::max<std::chrono::nanoseconds>(wait, std::chrono::milliseconds(1)));
      return wait;
    });
    return 0;
  }

 private:
  template <typename M, typename T, typename F>
  void take(fdds::DataReader* r, M& buf, T& tmp, StepRing<T>& ring, RejectLog& rejects, F parse) {
    dds::drain(r, buf, [&](const M& m) {
      const std::string why = parse(m, tmp);
      if (!why.empty()) return rejects.reject(m.k(), why);
      if (m.k() <= last_k_ || ring.has(m.k())) {
        return rejects.reject(m.k(), "a step from the past or a duplicate");
      }
      ring.put(m.k()) = tmp;
    });
  }

  void drain_inputs() {
    take(state_r_, state_msg_, state_tmp_, states_, state_rejects_, [&](const msg::JointState& m, JointSample& s) {
      last_state_at_ = Clock::now();
      return dds::from_msg(m, n_, s);
    });
    take(residual_r_, residual_msg_, residual_tmp_, residuals_, residual_rejects_,
         [&](const msg::Residual& m, DetectorResult& r) { return dds::from_msg(m, n_, r); });
    take(signature_r_, signature_msg_, signature_tmp_, signatures_, signature_rejects_,
         [&](const msg::FaultSignature& m, Signature& s) {
           IdentifierMethod method;
           return dds::from_msg(m, n_, s, method);
         });
    dds::drain(ack_r_, ack_msg_, [&](const msg::AlertAck& m) { on_ack(m); });
  }

  void process() {
    for (;;) {
      const int64_t k = last_k_ + 1;
      if (!(states_.has(k) && residuals_.has(k) && signatures_.has(k))) return;
      const JointSample& s = *states_.get(k);
      const SupervisorStep& out = supervisor_.step(s, *residuals_.get(k), *signatures_.get(k));
      publish(out, k);
      states_.erase(k);
      residuals_.erase(k);
      signatures_.erase(k);
      last_k_ = k;
      ++steps_;
      msg::SupervisorStatus st;
      st.k(k);
      st.diagnoses(static_cast<uint32_t>(supervisor_.diagnoses().size()));
      st.alerts(static_cast<uint32_t>(supervisor_.alerts().size()));
      st.commands(commands_);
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
    const std::string who = m.who().to_string();
    if (!supervisor_.acknowledge(m.id())) {
      if (m.id() > dds::kControllerAlertBase) return;  // the controller's own alert
      return ack_rejects_.reject(-1, "acknowledgement of unknown alert " + std::to_string(m.id()));
    }
    for (auto& e : events_) {
      if (e.alert.id != m.id() || e.alert.acknowledged) continue;
      e.alert.acknowledged = true;
      e.acknowledged_by = who.empty() ? "operator" : who;
      write_alert(e);
      log_->info("alert {} acknowledged by {}", m.id(), e.acknowledged_by);
    }
  }

  // A watched service silent for longer than the timeout during a run, or the state stream past
  // its deadline (realtime), is lost: once per service.
  void watch(Clock::time_point now) {
    if (last_k_ < 0 || last_k_ >= p_.steps - 1) return;
    const bool check_pids = now - last_pid_check_ >= std::chrono::milliseconds(5);
    if (check_pids) last_pid_check_ = now;
    for (const char* name : kWatched) {
      if (lost_.count(name) != 0) continue;
      const auto* peer = peers_.peer(name);
      std::string why;
      if (peer == nullptr) {
        why = "no heartbeat seen";
      } else if (check_pids && dds::HealthMonitor::process_gone(*peer)) {
        why = fmt::format("its process {} is gone", peer->last.pid());
      } else if (now - peer->seen > timeout_) {
        why = fmt::format("no heartbeat for {:.0f} ms",
                          std::chrono::duration<double, std::milli>(now - peer->seen).count());
      }
      // The state stream's deadline (the profile's 30 ms DDS deadline, timed here so that a
      // stall of this process is not held against the plant).
      if (name == std::string(dds::service::kPlant) && why.empty() && realtime_ &&
          last_state_at_ != Clock::time_point{} && now - last_state_at_ > timeout_) {
        why = fmt::format("no state for {:.0f} ms",
                          std::chrono::duration<double, std::milli>(now - last_state_at_).count());
      }
      if (why.empty()) continue;
      lost_.insert(name);
      const SupervisorStep& out = supervisor_.service_lost(name, why, last_k_, last_k_ * p_.dt);
      publish(out, last_k_);
    }
  }

  const SystemParams p_;
  std::shared_ptr<spdlog::logger> log_;
  dds::Node node_;
  std::unique_ptr<RobotModel> model_;
  Supervisor supervisor_;
  int n_;
  bool realtime_;
  std::chrono::nanoseconds timeout_;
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
  RejectLog state_rejects_, residual_rejects_, signature_rejects_, ack_rejects_;
  msg::JointState state_msg_;
  msg::Residual residual_msg_;
  msg::FaultSignature signature_msg_;
  msg::AlertAck ack_msg_;
  JointSample state_tmp_;
  DetectorResult residual_tmp_;
  Signature signature_tmp_;
  StepRing<JointSample> states_;
  StepRing<DetectorResult> residuals_;
  StepRing<Signature> signatures_;
  std::vector<dds::AlertEvent> events_;
  std::set<std::string> lost_;
  uint32_t commands_ = 0;
  Clock::time_point last_state_at_{}, last_pid_check_{};
  int64_t last_k_ = -1;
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
