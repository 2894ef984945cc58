// rfdi-controller: PD with feedforward acceleration (common/control/controller.h, seed eq. 27)
// on DDS. Answers every rfdi/plant/state with an rfdi/control/torque, carrying out the
// supervisor's rfdi/supervisor/accommodation from each command's declared step (CommandSchedule,
// the rule rfdi sim applies too).
//   lockstep: step k is computed only once rfdi/supervisor/status has reached k - L and every
//             command it counts has arrived, so the commands in force equal rfdi sim's.
//   realtime: every state is answered at once; a command whose step has passed applies now.
// States come through a StepJoin: after a gap (a stall anywhere) the controller goes on from the
// first state past it, answering every state it holds at once until it is current again. It watches the supervisor's heartbeat (PeerWatch): if the supervisor is lost
// during a run, the controller raises a critical alert itself and brakes every joint.
#include <algorithm>

#include "common/rules/command_schedule.h"
#include "common/sim/simulation.h"
#include "idl/rfdiPubSubTypes.h"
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
        bounds_(wire_bounds(p)),
        node_("rfdi-controller", p.dds_domain, p.dds_profile_file, dds::Dispatch::receive_thread(),
              security_of(p, dds::service::kController)),
        model_(make_estimator_model(p)),
        controller_(*model_, p.controller),
        n_(model_->dof()),
        lockstep_(p.mode == RunMode::kLockstep),
        join_(run_pace(p)),
        schedule_(p.supervisor.latency_steps),
        state_r_(node_.reader<msg::JointStatePubSubType>(dds::topic::kState, input_stream_reader(p))),
        accommodation_r_(node_.reader<msg::AccommodationCommandPubSubType>(dds::topic::kAccommodation, dds::profile::kEventReader)),
        // Only lockstep waits for the supervisor's progress.
        status_r_(lockstep_ ? node_.reader<msg::SupervisorStatusPubSubType>(dds::topic::kStatus, dds::profile::kStreamReader) : nullptr),
        torque_w_(node_.writer<msg::TorqueCommandPubSubType>(dds::topic::kTorque, dds::profile::kStreamWriter)),
        alert_w_(node_.writer<msg::AlertPubSubType>(dds::topic::kAlert, dds::profile::kEventWriter)),
        health_(node_, dds::service::kController, heartbeat_period(p),
                heartbeat_period(p)),  // no stream of it is read by its watcher (the supervisor)
        peers_(node_, lost_after(p), bounds_),
        state_rejects_(*log_, dds::topic::kState),
        command_rejects_(*log_, dds::topic::kAccommodation),
        status_rejects_(*log_, dds::topic::kStatus),
        health_rejects_(*log_, dds::topic::kHealth) {}

  void stop() override { node_.stop(); }

  int run() override {
    node_.enable();
    node_.run([&] {
      const auto now = Clock::now();
      peers_.update(now, [&](const std::string& why) { health_rejects_.reject(-1, why); });
      refer_to_plant(join_, peers_);
      take_inputs();
      watch_supervisor(now);
      process();
      if (health_.beat().state() == msg::STARTING && dds::Node::matched(state_r_) >= 1 &&
          (status_r_ == nullptr || dds::Node::matched(status_r_) >= 1) &&
          dds::Node::matched(torque_w_) >= dds::readers::kTorque) {
        health_.beat().state(msg::READY);
        log_->info("ready");
      }
      auto& b = health_.beat();
      b.last_step(join_.last());
      b.steps(steps_);
      b.rejected(state_rejects_.count() + command_rejects_.count() + status_rejects_.count() +
                 health_rejects_.count());
      health_.tick(Clock::now());
      return std::min<std::chrono::nanoseconds>(health_.until_due(Clock::now()),
                                                peers_.watch().stall_limit() / 2);
    });
    return 0;
  }

 private:
  void take_inputs() {
    auto& watch = peers_.watch();
    take_step<0>(state_r_, state_msg_, state_tmp_, join_, watch, dds::service::kPlant,
                 state_rejects_,
                 [&](const msg::JointState& m, JointSample& s) { return dds::from_msg(m, bounds_, s); });
    dds::drain_info(accommodation_r_, accommodation_msg_,
                    [&](const msg::AccommodationCommand& m, const fdds::SampleInfo& info) {
      dds::AccommodationEvent e;
      std::string why = watch.heard_from(dds::service::kSupervisor, dds::participant_of(info), Clock::now());
      if (why.empty()) why = dds::from_msg(m, bounds_, e);
      if (why.empty() && schedule_.add(e.seq, e.cmd, &why) == CommandSchedule::Add::kNew) {
        log_->info("accommodation #{} from step {}: {}", e.seq, e.cmd.apply_step, e.reason);
      }
      if (!why.empty()) command_rejects_.reject(m.decided_step(), why);
    });
    if (status_r_ == nullptr) return;
    dds::drain_info(status_r_, status_msg_, [&](const msg::SupervisorStatus& m, const fdds::SampleInfo& info) {
      dds::SupervisorProgress st;
      std::string why = watch.heard_from(dds::service::kSupervisor, dds::participant_of(info), Clock::now());
      if (why.empty()) why = dds::from_msg(m, bounds_, st);
      // The supervisor cannot be past a state the plant has not published (the newest this
      // controller has, give or take the pace's slack), nor count commands far ahead of those
      // received: either would hold the controller back for good.
      const int64_t newest = std::max(join_.newest(0), join_.last());
      if (why.empty() && st.k < status_.k) why = "a step from the past";
      if (why.empty() && st.k > newest + run_pace(p_).slack) {
        why = "step " + std::to_string(st.k) + " ahead of every state published (" + std::to_string(newest) + ")";
      }
      if (why.empty() && st.commands > schedule_.received() + CommandSchedule::kMaxSeqAhead) {
        why = std::to_string(st.commands) + " commands counted, far more than received";
      }
      if (!why.empty()) return status_rejects_.reject(m.k(), why);
      status_ = st;
    });
  }

  void process() {
    for (;;) {
      const int64_t k = join_.next();
      if (k < 0) return;
      if (lockstep_ && !schedule_.caught_up(k, status_.k, status_.commands)) return;
      if (k != join_.last() + 1) {
        log_->warn("skipped to step {} (steps {}..{} never arrived)", k, join_.last() + 1, k - 1);
      }
      // The commands in force from this step on, in the order issued (as rfdi sim applies them).
      schedule_.apply_due(k, [&](uint32_t seq, const AccommodationCommand& c) {
        controller_.set_accommodation(c);
        if (c.apply_step < k) {
          log_->warn("accommodation #{} applied at step {}, {} steps after its declared step", seq,
                     k, k - c.apply_step);
        }
      });
      step_.cmd = controller_.step(join_.get<0>(k));
      step_.q_ref = controller_.reference().q;
      step_.in_force = controller_.accommodation();
      dds::to_msg(step_, torque_msg_);
      torque_w_->write(&torque_msg_);
      join_.done(k);
      ++steps_;
      if (health_.beat().state() == msg::READY) health_.beat().state(msg::RUNNING);
      if (k == p_.steps - 1) health_.beat().state(msg::FINISHED);
    }
  }

  // The supervisor lost during a run: the controller raises the alert and stops the arm itself;
  // nothing the lost supervisor sent later applies.
  void watch_supervisor(Clock::time_point now) {
    const int64_t last = join_.last();
    std::vector<dds::PeerWatch::Event> events;
    peers_.watch().take_events(events);
    if (last >= 0 && last < p_.steps - 1) {
      const bool check_pids = now - last_pid_check_ >= std::chrono::milliseconds(5);
      if (check_pids) last_pid_check_ = now;
      static const std::vector<std::string> kWatched = {dds::service::kSupervisor};
      peers_.watch().watch(kWatched, now, check_pids, events);
    }
    for (const auto& e : events) {
      if (e.name != dds::service::kSupervisor) continue;
      if (e.kind == dds::PeerWatch::Event::kRestarted) {
        log_->warn("supervisor restarted: {}", e.why);
      } else if (e.kind == dds::PeerWatch::Event::kRecovered) {
        alert(Severity::kInfo, "supervisor answering again (" + e.why + "); the arm stays stopped",
              Action::kNone, false);
      } else if (!schedule_.is_cut_off()) {
        alert(Severity::kCritical,
              "supervisor stopped answering (" + e.why + "): safe_stop applied by the controller",
              Action::kSafeStop, true);
        controller_.set_accommodation(make_safe_stop(controller_.accommodation(), n_, last + 1));
        schedule_.cut_off();
      }
    }
  }

  void alert(Severity severity, const std::string& text, Action response, bool applied) {
    dds::AlertEvent e;
    e.alert.id = dds::kControllerAlertBase + ++alerts_;
    e.alert.severity = severity;
    e.alert.joint = -1;
    e.alert.k = join_.last();
    e.alert.t = join_.last() * p_.dt;
    e.alert.text = text;
    e.alert.response = response;
    e.alert.applied = applied;
    e.source = dds::service::kController;
    msg::Alert m;
    dds::to_msg(e, m);
    alert_w_->write(&m);
    log_->log(severity == Severity::kCritical ? spdlog::level::critical : spdlog::level::info,
              "alert {}: {}", e.alert.id, e.alert.text);
  }

  const SystemParams p_;
  std::shared_ptr<spdlog::logger> log_;
  dds::WireBounds bounds_;
  dds::Node node_;
  std::unique_ptr<RobotModel> model_;
  Controller controller_;
  int n_;
  bool lockstep_;
  StepJoin<JointSample> join_;
  CommandSchedule schedule_;
  fdds::DataReader* state_r_;
  fdds::DataReader* accommodation_r_;
  fdds::DataReader* status_r_;
  fdds::DataWriter* torque_w_;
  fdds::DataWriter* alert_w_;
  dds::HealthWriter health_;
  dds::HealthMonitor peers_;
  RejectLog state_rejects_, command_rejects_, status_rejects_, health_rejects_;
  msg::JointState state_msg_;
  msg::AccommodationCommand accommodation_msg_;
  msg::SupervisorStatus status_msg_;
  msg::TorqueCommand torque_msg_;
  dds::TorqueStep step_;
  JointSample state_tmp_;
  dds::SupervisorProgress status_{-1, 0, 0, 0};
  Clock::time_point last_pid_check_{};
  uint64_t alerts_ = 0;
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
