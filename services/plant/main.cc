// rfdi-plant: the simulated arm (common/plant) on DDS. Publishes rfdi/plant/state and
// rfdi/plant/truth every step and applies the controller's rfdi/control/torque.
//   lockstep: state k, then wait for the torque answering k, then advance (all in Fast DDS's
//             receive thread, as the answer arrives).
//   realtime: paced by CLOCK_MONOTONIC at 1/dt; a command that has not arrived by the next
//             step's tick is a miss: the last torque is held, and after plant.command_miss_limit
//             consecutive misses every joint is braked (CommandWatchdog: latched; the arm stays
//             braked) and a critical alert names the plant and the missed commands. The loop
//             never writes to DDS itself: state, truth and heartbeats go out through an Outbox,
//             so a writer that blocks (common/dds/outbox.h) cannot stop it stepping and braking.
// It starts a run only when every other service reports READY (their readers matched).
#include <sys/resource.h>

#include <chrono>
#include <set>
#include <thread>

#include "common/rules/command_schedule.h"
#include "common/util/realtime.h"
#include "common/sim/simulation.h"
#include "idl/rfdiPubSubTypes.h"
#include "services/common/peers.h"
#include "services/common/service.h"

namespace rfdi {
namespace {

using namespace std::chrono_literals;
using dds::Clock;

double cpu_seconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

std::string joint_list(const JointMask& m, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) {
    if (m[i]) s += (s.empty() ? "" : ",") + std::to_string(i + 1);
  }
  return s.empty() ? "none" : s;
}

class PlantService : public Service {
 public:
  PlantService(const SystemParams& p, std::shared_ptr<spdlog::logger> log)
      : p_(p),
        log_(std::move(log)),
        bounds_(wire_bounds(p)),
        node_("rfdi-plant", p.dds_domain, p.dds_profile_file,
              p.mode == RunMode::kRealtime ? dds::Dispatch::poll_every(std::chrono::milliseconds(1))
                                   : dds::Dispatch::receive_thread(),
              security_of(p, dds::service::kPlant)),
        plant_(make_plant_robot(p), p.plant),
        n_(static_cast<int>(p.plant.q0.size())),
        state_w_(node_.writer<msg::JointStatePubSubType>(dds::topic::kState, dds::profile::kStateWriter)),
        truth_w_(node_.writer<msg::PlantTruthPubSubType>(dds::topic::kTruth, dds::profile::kStreamWriter)),
        torque_r_(node_.reader<msg::TorqueCommandPubSubType>(dds::topic::kTorque, input_stream_reader(p))),
        inject_r_(node_.reader<msg::FaultInjectionPubSubType>(dds::topic::kInject, dds::profile::kEventReader)),
        injected_w_(node_.writer<msg::InjectionResultPubSubType>(dds::topic::kInjected, dds::profile::kEventWriter)),
        alert_w_(node_.writer<msg::AlertPubSubType>(dds::topic::kAlert, dds::profile::kEventWriter)),
        health_(node_, dds::service::kPlant, heartbeat_period(p),
                p.streaming_heartbeat_period_s),
        peers_(node_, lost_after(p), bounds_),
        watchdog_(p.command_miss_limit),
        rejects_(*log_, dds::topic::kTorque),
        inject_rejects_(*log_, dds::topic::kInject),
        health_rejects_(*log_, dds::topic::kHealth) {
    held_cmd_.k = -1;
    held_cmd_.tau = Vec::Zero(n_);
  }

  void stop() override { node_.stop(); }

  int run() override {
    node_.enable();
    if (!wait_for_peers()) return node_.stopped() ? 0 : 1;
    if (p_.mode == RunMode::kRealtime) {
      outbox_ = std::make_unique<dds::Outbox>(4096);
      health_.send_through(outbox_.get());
    }
    health_.beat().state(msg::RUNNING);
    health_.tick(Clock::now(), true);
    log_->info("running {} steps in {} mode (start-up took {:.2f} s of CPU)", p_.steps, run_mode_name(p_.mode),
               cpu_seconds());
    if (p_.mode != RunMode::kRealtime) {
      run_lockstep();
      return 0;
    }
    finish(run_realtime());
    while (!node_.stopped()) {
      node_.wait(health_.until_due(Clock::now()));
      take_command(plant_.step_index(), true);  // late answers; unread ones would keep waking us
      take_injections();
      beat(Clock::now());
    }
    return 0;
  }

 private:
  // The run is over (completed, or stopped early): the last heartbeat says so and carries the
  // step statistics the recorder reports; the log says the same.
  void finish(bool completed) {
    finished_ = true;
    update_beat();
    health_.beat().state(completed ? msg::FINISHED : msg::SHUTTING_DOWN);
    health_.tick(Clock::now(), true);
    log_->info("{} {} steps; step period p50 {:.1f} us, p99 {:.1f} us, max {:.1f} us; {} missed "
               "commands ({} of them answered late, at most {} in a row, up to step {}); {} "
               "overruns (schedule moved); {} dropped inputs",
               completed ? "finished" : "stopped after", plant_.step_index(),
               periods_.quantile(0.5), periods_.quantile(0.99), periods_.max(), watchdog_.misses(), late_,
               watchdog_.longest_run(), watchdog_.longest_run_end(), overruns_, rejected());
    if (outbox_ != nullptr) {
      log_->info("outbox: longest write {:.1f} ms, {} writes dropped (queue full)",
                 outbox_->longest_write_s() * 1e3, outbox_->dropped());
    }
  }

  bool wait_for_peers() {
    const auto give_up = Clock::now() + 60s;
    std::string last_missing;
    while (!node_.stopped()) {
      const auto now = Clock::now();
      peers_.update(now, [&](const std::string& why) { health_rejects_.reject(-1, why); });
      take_injections();  // before the run: from their onset, or from step 0
      const bool mine = dds::Node::matched(state_w_) >= dds::readers::kState &&
                        dds::Node::matched(truth_w_) >= dds::readers::kTruth &&
                        dds::Node::matched(torque_r_) >= 1;
      if (mine) health_.beat().state(msg::READY);
      health_.tick(now);
      const std::string missing = peers_not_ready(peers_, dds::service::kPlant);
      if (mine && missing.empty()) return true;
      if (missing != last_missing) {
        if (!missing.empty()) log_->info("waiting for: {}", missing);
        last_missing = missing;
      }
      if (now > give_up) {
        log_->error("no run: after 60 s still waiting for {}",
                    missing.empty() ? std::string("my readers and writers to match") : missing);
        return false;
      }
      node_.wait(std::min<std::chrono::nanoseconds>(health_.until_due(now), 5ms));
    }
    return false;
  }

  // Applies the waiting injections (rfdi/plant/inject) from their onset, or from the step about
  // to be simulated if that has passed, and answers each on rfdi/plant/injected.
  void take_injections() {
    dds::drain(inject_r_, inject_msg_, [&](const msg::FaultInjection& m) {
      if (injections_seen_.count(m.id()) != 0) return;  // a repeat (transient-local replay)
      if (injections_seen_.size() >= dds::kMaxEvents) {
        return inject_rejects_.reject(-1, "more than " + std::to_string(dds::kMaxEvents) + " injections");
      }
      injections_seen_.insert(m.id());
      dds::InjectionOutcome o;
      o.id = m.id();
      FaultSpec f;
      std::string why = finished_ ? std::string("the run is over") : dds::from_msg(m, bounds_, f);
      // Its answer must be a step of the run (InjectionResult.onset_step < steps).
      if (why.empty() && f.onset_s >= p_.duration_s) why = "the onset is after the run's end";
      if (why.empty()) {
        try {
          o.fault = plant_.inject(f);
          o.onset_step = std::llround(o.fault.onset_s / p_.dt);
          o.applied = true;
        } catch (const std::invalid_argument& e) {
          why = e.what();
        }
      }
      if (o.applied) {
        log_->warn("fault injected by {}: joint {} {} from step {} (t = {:.3f} s){}",
                   m.who().to_string(), o.fault.joint + 1, fault_type_name(o.fault.type),
                   o.onset_step, o.fault.onset_s,
                   o.fault.onset_s != m.onset_s() && m.onset_s() > 0
                       ? fmt::format(" (asked for t = {:.3f} s, already simulated)", m.onset_s())
                       : std::string());
      } else {
        o.reason = why;
        o.fault.joint = static_cast<int>(m.joint()) - 1;
        if (!dds::from_wire(m.type(), o.fault.type)) o.fault.type = FaultType::kFreeSwinging;
        log_->warn("injection {} refused: {}", m.id(), why);
      }
      msg::InjectionResult r;
      dds::to_msg(o, r);
      if (outbox_ != nullptr) {
        outbox_->post([w = injected_w_, r]() mutable { w->write(&r); }, /*droppable=*/false);
      } else {
        injected_w_->write(&r);
      }
    });
  }

  void publish() {
    const auto now = Clock::now();
    if (published_once_) {
      periods_.add(std::chrono::duration<double, std::micro>(now - last_publish_).count());
    }
    published_once_ = true;
    last_publish_ = now;
    dds::to_msg(plant_.sample(), state_msg_);
    dds::to_msg(plant_.truth(), truth_msg_);
    health_.streamed(now);  // the supervisor reads the state: a sign of life
    if (outbox_ != nullptr) {
      outbox_->post([s = state_w_, t = truth_w_, state = state_msg_, truth = truth_msg_]() mutable {
        s->write(&state);
        t->write(&truth);
      });
      return;
    }
    state_w_->write(&state_msg_);
    truth_w_->write(&truth_msg_);
  }

  // Takes the waiting torque commands; true if the one answering step k is among them.
  bool take_command(int64_t k, bool realtime) {
    bool got = false;
    dds::drain_info(torque_r_, torque_msg_, [&](const msg::TorqueCommand& m, const dds::fdds::SampleInfo& info) {
      std::string why = peers_.watch().check_source(dds::service::kController, dds::participant_of(info));
      if (why.empty()) why = dds::from_msg(m, bounds_, torque_);
      if (!why.empty()) return rejects_.reject(m.k(), why);
      if (torque_.cmd.k == k) {
        cmd_ = torque_.cmd;
        got = true;
      } else if (torque_.cmd.k < k && realtime) {
        ++late_;  // already counted as a miss when its step passed
      } else if (torque_.cmd.k < k) {
        rejects_.reject(torque_.cmd.k, "a step from the past (expected " + std::to_string(k) + ")");
      } else {
        rejects_.reject(torque_.cmd.k, "a step not yet sampled (at " + std::to_string(k) + ")");
      }
    });
    return got;
  }

  void update_beat() {
    auto& b = health_.beat();
    b.last_step(plant_.step_index());
    b.steps(static_cast<uint64_t>(plant_.step_index()));
    b.rejected(rejected());
    b.deadline_misses(watchdog_.misses());
    b.detail(fmt::format("{} overruns", overruns_));
    fill_period_stats(b, periods_);
  }

  // Publishes the heartbeat if one is due (the statistics are computed only then). Also takes
  // the others' heartbeats: a reader left with data would keep waking the wait set.
  void beat(Clock::time_point now) {
    peers_.update(now, [&](const std::string& why) { health_rejects_.reject(-1, why); });
    if (health_.until_due(now).count() > 0) return;
    update_beat();
    health_.tick(now);
  }

  // Applies cmd_ over [k, k+1], logging brake changes and the arm coming to rest.
  void advance(const char* why) {
    if (cmd_.brake != last_brake_) {
      JointMask on{};
      for (int i = 0; i < n_; ++i) on[i] = cmd_.brake[i] && !last_brake_[i];
      if (joint_list(on, n_) != "none") {
        log_->warn("brakes engaged on joint(s) {} at step {} ({})", joint_list(on, n_),
                   plant_.step_index(), why);
      }
      last_brake_ = cmd_.brake;
    }
    plant_.step(cmd_);
    bool all_held = true;
    for (int i = 0; i < n_; ++i) all_held &= plant_.truth().held[i];
    if (all_held && !at_rest_logged_) {
      log_->warn("arm at rest: every joint held at step {}", plant_.step_index());
    }
    at_rest_logged_ = all_held;
  }

  // Lockstep, in Fast DDS's receive thread (Dispatch::kReceiveThread): the torque answering
  // step k advances the arm at once and publishes state k + 1, without waking another thread.
  void run_lockstep() {
    publish();
    node_.run([&] {
      take_injections();  // from the step about to be simulated at the latest
      if (!finished_ && take_command(plant_.step_index(), false)) {
        advance("command");
        if (plant_.step_index() < p_.steps) {
          publish();
        } else {
          finish(true);
        }
      } else if (finished_) {
        take_command(plant_.step_index(), true);  // nothing more is expected; keep it drained
      }
      const auto now = Clock::now();
      beat(now);
      return health_.until_due(now);
    });
    if (!finished_) finish(false);
  }

  bool run_realtime() {
    const auto dt = std::chrono::nanoseconds(static_cast<int64_t>(p_.dt * 1e9));
    auto t0 = Clock::now() + 2ms;
    if (p_.realtime.fifo && p_.realtime.loop_priority > p_.realtime.priority) {
      if (const std::string why = raise_this_thread(p_.realtime.loop_priority); why.empty()) {
        log_->info("realtime: the loop thread at SCHED_FIFO {}", p_.realtime.loop_priority);
      } else {
        log_->warn("realtime: the loop thread stays as it was: {}", why);
      }
    }
    log_->info("realtime: step 0 at mono_ns {}",
               std::chrono::duration_cast<std::chrono::nanoseconds>(t0.time_since_epoch()).count());
    while (plant_.step_index() < p_.steps) {
      if (node_.stopped()) return false;
      const int64_t k = plant_.step_index();
      // More than a period behind (the machine stalled us): start this step now and move the
      // schedule with it, rather than run late steps back to back without waiting for answers.
      const auto late = Clock::now() - (t0 + k * dt);
      if (late > dt) {
        t0 += late;
        ++overruns_;
      }
      std::this_thread::sleep_until(t0 + k * dt);
      publish();
      // The answer has until the next step's tick. The plant sleeps to it and then takes what
      // came: one wake-up of this thread per step, none per command (the readers do not wake
      // it: Dispatch::kPoll, and it never waits on them while running).
      std::this_thread::sleep_until(t0 + (k + 1) * dt);
      const bool got = take_command(k, true);
      if (got) {
        held_cmd_ = cmd_;
      } else {
        cmd_ = held_cmd_;  // the last torque, held
      }
      if (watchdog_.step(got, k)) watchdog_alert(k);
      watchdog_.enforce(cmd_, n_);
      cmd_.k = k;
      take_injections();
      advance(got && !watchdog_.tripped() ? "command" : watchdog_.tripped() ? "watchdog" : "held command");
      beat(Clock::now());
    }
    return true;
  }

  // The watchdog braked the arm: a critical alert (the operator sees why the arm stopped), and the
  // log.
  void watchdog_alert(int64_t k) {
    const std::string text = fmt::format(
        "plant: no torque command for {} consecutive steps (steps {}..{}): every joint braked by "
        "the plant's watchdog",
        watchdog_.consecutive(), k - watchdog_.consecutive() + 1, k);
    log_->error("{}", text);
    dds::AlertEvent e;
    e.alert.id = dds::kPlantAlertBase + 1;
    e.alert.severity = Severity::kCritical;
    e.alert.joint = -1;
    e.alert.k = k;
    e.alert.t = k * p_.dt;
    e.alert.text = text;
    e.alert.response = Action::kSafeStop;
    e.alert.applied = true;
    e.source = dds::service::kPlant;
    msg::Alert m;
    dds::to_msg(e, m);
    outbox_->post([w = alert_w_, m]() mutable { w->write(&m); }, /*droppable=*/false);
  }

  [[nodiscard]] uint64_t rejected() const {
    return rejects_.count() + inject_rejects_.count() + health_rejects_.count();
  }

  const SystemParams p_;
  std::shared_ptr<spdlog::logger> log_;
  dds::WireBounds bounds_;
  dds::Node node_;
  Plant plant_;
  int n_;
  dds::fdds::DataWriter* state_w_;
  dds::fdds::DataWriter* truth_w_;
  dds::fdds::DataReader* torque_r_;
  dds::fdds::DataReader* inject_r_;
  dds::fdds::DataWriter* injected_w_;
  dds::fdds::DataWriter* alert_w_;
  msg::FaultInjection inject_msg_;
  std::set<uint64_t> injections_seen_;
  dds::HealthWriter health_;
  dds::HealthMonitor peers_;
  CommandWatchdog watchdog_;
  RejectLog rejects_, inject_rejects_, health_rejects_;
  std::unique_ptr<dds::Outbox> outbox_;  // realtime only; destroyed (drained) first
  msg::JointState state_msg_;
  msg::PlantTruth truth_msg_;
  msg::TorqueCommand torque_msg_;
  dds::TorqueStep torque_;
  TorqueCommand cmd_, held_cmd_;
  JointMask last_brake_{};
  bool at_rest_logged_ = false;
  PeriodHistogram periods_;
  bool published_once_ = false;
  Clock::time_point last_publish_{};
  uint64_t late_ = 0, overruns_ = 0;
  bool finished_ = false;
};

}  // namespace
}  // namespace rfdi

int main(int argc, char** argv) {
  return rfdi::service_main(argc, argv, rfdi::dds::service::kPlant, {},
                            [](const rfdi::SystemParams& p, auto log, CLI::App&) {
                              return std::make_unique<rfdi::PlantService>(p, log);
                            });
}
