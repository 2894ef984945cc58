// rfdi-controller: PD with feedforward acceleration (common/control/controller.h, seed eq. 27)
// on DDS. Answers every rfdi/plant/state with an rfdi/control/torque, carrying out the
// supervisor's rfdi/supervisor/accommodation from each command's declared step.
//   lockstep: step k is computed only once rfdi/supervisor/status has reached k - L and every
//             command it counts has arrived, so the commands in force equal rfdi sim's.
//   realtime: every state is answered at once; a command whose step has passed applies now.
// It watches the supervisor's heartbeat: if the supervisor falls silent for dds.service_timeout_ms
// during a run, the controller raises a critical alert itself and brakes every joint.
#include <algorithm>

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

class ControllerService : public Service {
 public:
  ControllerService(const SystemParams& p, std::shared_ptr<spdlog::logger> log)
      : p_(p),
        log_(std::move(log)),
        node_("rfdi-controller", p.dds_domain, p.dds_profile_file, dds::Dispatch::receive_thread()),
        model_(make_estimator_model(p)),
        controller_(*model_, p.controller),
        n_(model_->dof()),
        lockstep_(p.mode == "lockstep"),
        latency_(p.supervisor.latency_steps),
        timeout_(lost_after(p)),
        state_r_(node_.reader<msg::JointStatePubSubType>(dds::topic::kState, dds::profile::kStreamReader)),
        accommodation_r_(node_.reader<msg::AccommodationCommandPubSubType>(dds::topic::kAccommodation, dds::profile::kEventReader)),
        // Only lockstep waits for the supervisor's progress.
        status_r_(lockstep_ ? node_.reader<msg::SupervisorStatusPubSubType>(dds::topic::kStatus, dds::profile::kStreamReader) : nullptr),
        torque_w_(node_.writer<msg::TorqueCommandPubSubType>(dds::topic::kTorque, dds::profile::kStreamWriter)),
        alert_w_(node_.writer<msg::AlertPubSubType>(dds::topic::kAlert, dds::profile::kEventWriter)),
        health_(node_, dds::service::kController, p.heartbeat_period_s),
        peers_(node_),
        state_rejects_(*log_, dds::topic::kState),
        command_rejects_(*log_, dds::topic::kAccommodation),
        status_rejects_(*log_, dds::topic::kStatus) {
    commands_.reserve(64);
  }

  void stop() override { node_.stop(); }

  int run() override {
    node_.enable();
    node_.run([&] {
      dds::drain(state_r_, state_msg_, [&](const msg::JointState& m) { on_state(m); });
      dds::drain(accommodation_r_, accommodation_msg_,
                 [&](const msg::AccommodationCommand& m) { on_command(m); });
      if (status_r_ != nullptr) {
        dds::drain(status_r_, status_msg_, [&](const msg::SupervisorStatus& m) {
          if (m.k() < status_k_) return status_rejects_.reject(m.k(), "a step from the past");
          status_k_ = m.k();
          status_commands_ = m.commands();
        });
      }
      const auto now = Clock::now();
      peers_.update(now);
      watch_supervisor(now);
      process();
      if (health_.beat().state() == msg::STARTING && dds::Node::matched(state_r_) >= 1 &&
          (status_r_ == nullptr || dds::Node::matched(status_r_) >= 1) &&
          dds::Node::matched(torque_w_) >= dds::readers::kTorque) {
        health_.beat().state(msg::READY);
        log_->info("ready");
      }
      auto& b = health_.beat();
      b.last_step(last_k_);
      b.steps(steps_);
      b.rejected(state_rejects_.count() + command_rejects_.count() + status_rejects_.count());
      health_.tick(now);
      const auto wait = std::min<std::chrono::nanoseconds>(health_.until_due(now), timeout_ / 4);
      peers_.waiting_until(Clock::now() + wait);
      return wait;
    });
    return 0;
  }

 private:
  void on_state(const msg::JointState& m) {
    const std::string why = dds::from_msg(m, n_, tmp_);
    if (!why.empty()) return state_rejects_.reject(m.k(), why);
    if (tmp_.k <= last_k_ || states_.has(tmp_.k)) {
      return state_rejects_.reject(tmp_.k, "a step from the past or a duplicate");
    }
    states_.put(tmp_.k) = tmp_;
  }

  void on_command(const msg::AccommodationCommand& m) {
    dds::AccommodationEvent e;
    const std::string why = dds::from_msg(m, n_, e);
    if (!why.empty()) return command_rejects_.reject(m.decided_step(), why);
    for (const auto& c : commands_) {
      if (c.seq == e.seq) return;  // a repeat (transient-local replay)
    }
    log_->info("accommodation #{} from step {}: {}", e.seq, e.cmd.apply_step, e.reason);
    commands_.push_back(std::move(e));
    std::sort(commands_.begin(), commands_.end(),
              [](const auto& a, const auto& b) { return a.seq < b.seq; });
  }

  // Lockstep: the supervisor has processed k - L and every command it issued up to then is here.
  [[nodiscard]] bool supervisor_caught_up(int64_t k) const {
    if (!lockstep_ || supervisor_lost_) return true;
    if (k - latency_ < 0) return true;
    return status_k_ >= k - latency_ && commands_.size() >= status_commands_;
  }

  void process() {
    for (;;) {
      const int64_t k = last_k_ + 1;
      const JointSample* s = states_.get(k);
      if (s == nullptr) {
        // Realtime: a state may be overtaken (e.g. after a stall); answer the newest one.
        if (lockstep_ || !skip_to_newest()) return;
        continue;
      }
      if (!supervisor_caught_up(k)) return;
      // The commands in force from this step on, in the order issued (as rfdi sim applies them).
      for (auto& c : commands_) {
        if (c.seq > applied_seq_ && c.cmd.apply_step <= k) {
          controller_.set_accommodation(c.cmd);
          applied_seq_ = c.seq;
          if (c.cmd.apply_step < k) {
            log_->warn("accommodation #{} applied at step {}, {} steps after its declared step",
                       c.seq, k, k - c.cmd.apply_step);
          }
        }
      }
      step_.cmd = controller_.step(*s);
      step_.q_ref = controller_.reference().q;
      step_.in_force = controller_.accommodation();
      dds::to_msg(step_, torque_msg_);
      torque_w_->write(&torque_msg_);
      states_.erase(k);
      last_k_ = k;
      ++steps_;
      if (health_.beat().state() == msg::READY) health_.beat().state(msg::RUNNING);
      if (k == p_.steps - 1) health_.beat().state(msg::FINISHED);
    }
  }

  bool skip_to_newest() {
    for (int64_t k = last_k_ + 2; k < last_k_ + 64; ++k) {
      if (states_.has(k)) {
        log_->warn("skipped to step {} (steps {}..{} never arrived)", k, last_k_ + 1, k - 1);
        last_k_ = k - 1;
        return true;
      }
    }
    return false;
  }

  void watch_supervisor(Clock::time_point now) {
    if (supervisor_lost_ || last_k_ < 0 || last_k_ >= p_.steps - 1) return;
    const auto* sup = peers_.peer(dds::service::kSupervisor);
    if (sup == nullptr) return;
    std::string why;
    if (now - last_pid_check_ >= std::chrono::milliseconds(5)) {
      last_pid_check_ = now;
      if (dds::HealthMonitor::process_gone(*sup)) why = fmt::format("its process {} is gone", sup->last.pid());
    }
    if (why.empty() && now - sup->seen > timeout_) {
      why = fmt::format("no heartbeat for {:.0f} ms",
                        std::chrono::duration<double, std::milli>(now - sup->seen).count());
    }
    if (why.empty()) return;
    supervisor_lost_ = true;
    dds::AlertEvent e;
    e.alert.id = dds::kControllerAlertBase + 1;
    e.alert.severity = Severity::kCritical;
    e.alert.joint = -1;
    e.alert.k = last_k_;
    e.alert.t = last_k_ * p_.dt;
    e.alert.text = "supervisor stopped answering (" + why + "): safe_stop applied by the controller";
    e.alert.response = Action::kSafeStop;
    e.alert.applied = true;
    e.source = dds::service::kController;
    msg::Alert m;
    dds::to_msg(e, m);
    alert_w_->write(&m);
    log_->critical("alert {}: {}", e.alert.id, e.alert.text);
    AccommodationCommand safe = controller_.accommodation();
    for (int i = 0; i < n_; ++i) safe.joint[i] = JointAction::kBrake;
    safe.stop = true;
    safe.apply_step = last_k_ + 1;
    controller_.set_accommodation(safe);
    applied_seq_ = UINT32_MAX;  // nothing the lost supervisor sent later applies
  }

  const SystemParams p_;
  std::shared_ptr<spdlog::logger> log_;
  dds::Node node_;
  std::unique_ptr<RobotModel> model_;
  Controller controller_;
  int n_;
  bool lockstep_;
  int latency_;
  std::chrono::nanoseconds timeout_;
  fdds::DataReader* state_r_;
  fdds::DataReader* accommodation_r_;
  fdds::DataReader* status_r_;
  fdds::DataWriter* torque_w_;
  fdds::DataWriter* alert_w_;
  dds::HealthWriter health_;
  dds::HealthMonitor peers_;
  RejectLog state_rejects_, command_rejects_, status_rejects_;
  msg::JointState state_msg_;
  msg::AccommodationCommand accommodation_msg_;
  msg::SupervisorStatus status_msg_;
  msg::TorqueCommand torque_msg_;
  dds::TorqueStep step_;
  JointSample tmp_;
  StepRing<JointSample> states_;
  std::vector<dds::AccommodationEvent> commands_;
  uint32_t applied_seq_ = 0;
  int64_t status_k_ = -1;
  uint32_t status_commands_ = 0;
  bool supervisor_lost_ = false;
  Clock::time_point last_pid_check_{};
  int64_t last_k_ = -1;
  uint64_t steps_ = 0;
};

}  // namespace
}  // namespace rfdi

int main(int argc, char** argv) {
  return rfdi::service_main(argc, argv, rfdi::dds::service::kController, {},
                            [](const rfdi::SystemParams& p, auto log, CLI::App&) {
                              return std::make_unique<rfdi::ControllerService>(p, log);
                            });
}
