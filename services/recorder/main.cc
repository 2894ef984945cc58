// rfdi-recorder: scores a run from the topics, with the same Evaluator and report code as
// `rfdi sim`, and writes the JSON report (and, if asked, the CSV trace). It joins every stream by
// step; it scores step k once the supervisor's status has reached k and every diagnosis and
// alert that status counts has arrived, so it sees exactly what the in-process simulation sees.
// Every sample is taken from its owner's participant only (an alert: from the service it names as
// its source), translated with the run's bounds.
// When the plant's final heartbeat says the run is over (FINISHED, or SHUTTING_DOWN when it was
// stopped early, with the step it stopped at) it writes the report once it has the plant's last
// step, or once nothing has come for a second, and exits 0. On SIGINT/SIGTERM before that, it
// writes what it has scored. "complete" in "timing" is true only if every step of the run was
// scored with every stream.
// --record FILE: every sample of every topic as it came (before any check: the recording is of
// the bus), as MCAP (common/record/recording.h), with its source timestamp and reception time;
// the configuration first, the report last. Only then are the topics this service does not read
// (injections, detections, commands, acknowledgements, heartbeats) subscribed to, and samples
// serialized. Not in realtime: rfdi/supervisor/status, which nobody reads there; subscribing to
// it at 1 kHz cost more CPU than the rest of the recording (README "Recordings"), on the two
// cores the realtime loop shares. A recording that cannot be written is given up (logged; the
// file keeps its whole chunks), the run goes on, and the exit status is 1.
#include <algorithm>
#include <map>
#include <set>

#include "common/record/recording.h"
#include "common/report/report.h"
#include "common/report/trace.h"
#include "common/sim/simulation.h"
#include "common/util/step_ring.h"
#include "idl/rfdiPubSubTypes.h"
#include "services/common/peers.h"
#include "services/common/service.h"

namespace rfdi {
namespace {

namespace fdds = eprosima::fastdds::dds;
using namespace std::chrono_literals;
using dds::Clock;

struct Step {
  bool state = false, truth = false, torque = false, residual = false, signature = false;
  bool status = false;
  JointSample sample;
  PlantTruth truth_v;
  dds::TorqueStep torque_v;
  DetectorResult det;
  Signature sig;
  dds::SupervisorProgress st;
  [[nodiscard]] bool complete(bool need_status) const {
    return state && truth && torque && residual && signature && (status || !need_status);
  }
};

class RecorderService : public Service {
 public:
  static constexpr int64_t kRing = 8192;
  RecorderService(const SystemParams& p, std::shared_ptr<spdlog::logger> log, std::string report,
                  std::string trace, const std::string& record)
      : p_(p),
        log_(std::move(log)),
        report_path_(std::move(report)),
        bounds_(wire_bounds(p)),
        node_("rfdi-recorder", p.dds_domain, p.dds_profile_file, dds::Dispatch::poll_every(std::chrono::milliseconds(5)),
              security_of(p, dds::service::kRecorder)),
        n_(static_cast<int>(p.plant.q0.size())),
        lockstep_(p.mode == RunMode::kLockstep),
        eval_(p_),
        ring_(kRing),
        state_r_(node_.reader<msg::JointStatePubSubType>(dds::topic::kState, dds::profile::kStreamReader)),
        truth_r_(node_.reader<msg::PlantTruthPubSubType>(dds::topic::kTruth, dds::profile::kStreamReader)),
        torque_r_(node_.reader<msg::TorqueCommandPubSubType>(dds::topic::kTorque, dds::profile::kStreamReader)),
        residual_r_(node_.reader<msg::ResidualPubSubType>(dds::topic::kResidual, dds::profile::kStreamReader)),
        signature_r_(node_.reader<msg::FaultSignaturePubSubType>(dds::topic::kSignature, dds::profile::kStreamReader)),
        // The supervisor's progress orders the events exactly in lockstep; realtime does without.
        status_r_(lockstep_ ? node_.reader<msg::SupervisorStatusPubSubType>(dds::topic::kStatus, dds::profile::kStreamReader) : nullptr),
        diagnosis_r_(node_.reader<msg::FaultDiagnosisPubSubType>(dds::topic::kDiagnosis, dds::profile::kEventReader)),
        alert_r_(node_.reader<msg::AlertPubSubType>(dds::topic::kAlert, dds::profile::kEventReader)),
        injected_r_(node_.reader<msg::InjectionResultPubSubType>(dds::topic::kInjected, dds::profile::kEventReader)),
        health_(node_, dds::service::kRecorder, heartbeat_period(p),
                heartbeat_period(p)),  // no stream of it is read by its watcher (the supervisor)
        peers_(node_, lost_after(p), bounds_),
        rejects_{RejectLog(*log_, dds::topic::kState), RejectLog(*log_, dds::topic::kTruth),
                 RejectLog(*log_, dds::topic::kTorque), RejectLog(*log_, dds::topic::kResidual),
                 RejectLog(*log_, dds::topic::kSignature), RejectLog(*log_, dds::topic::kStatus),
                 RejectLog(*log_, dds::topic::kDiagnosis), RejectLog(*log_, dds::topic::kAlert),
                 RejectLog(*log_, dds::topic::kInjected), RejectLog(*log_, dds::topic::kHealth)} {
    if (!trace.empty()) trace_ = std::make_unique<TraceWriter>(trace, n_);
    for (int i = 0; i < n_; ++i) classes_[i] = FaultClass::kNone;
    if (!record.empty()) start_recording(record);
  }

  void stop() override { node_.stop(); }

  int run() override {
    node_.enable();
    Clock::time_point finished_at{};
    while (!node_.stopped()) {
      drain();
      process();
      const auto now = Clock::now();
      peers_.update(now, [&](const std::string& why) { rejects_[kHealth].reject(-1, why); });
      if (health_.beat().state() == msg::STARTING && ready()) {
        health_.beat().state(msg::READY);
        log_->info("ready");
      }
      auto& b = health_.beat();
      b.last_step(last_k_);
      b.steps(static_cast<uint64_t>(last_k_ + 1));
      b.rejected(rejected());
      health_.tick(now);
      // The plant is done (its run finished, or it was stopped early): the report is written
      // once the plant's last step is scored, or once nothing new has come for a second (a
      // step that never became complete: a sample lost, a service gone).
      const auto* plant = peers_.peer(dds::service::kPlant);
      const bool plant_done = plant != nullptr && (plant->last.state() == msg::FINISHED ||
                                                   plant->last.state() == msg::SHUTTING_DOWN);
      // A plant that died, or that is alive but has said nothing for kPlantSilenceLimit (its
      // writes blocked, the process stopped): whatever it published is all there will be. The
      // silence is the one the recorder was awake for: PeerWatch does not count its own stalls.
      if (plant != nullptr && !plant_done && !plant_gone_ && now - plant_checked_ > 20ms) {
        plant_checked_ = now;
        if (peers_.watch().local(plant->last) && dds::HealthMonitor::process_gone(plant->last.pid())) {
          plant_gone_ = true;
          gone_step_ = newest_k_;
          log_->warn("the plant (pid {}) is gone: recording up to step {}", plant->last.pid(), newest_k_);
        } else if (now - plant->alive > plant_silence_limit()) {
          plant_gone_ = true;
          gone_step_ = newest_k_;
          log_->warn("the plant (pid {}) has been silent for {:.1f} s: taken for gone, recording up to step {}",
                     plant->last.pid(), std::chrono::duration<double>(now - plant->alive).count(), newest_k_);
        }
      }
      if (plant_done || plant_gone_) {
        // FINISHED: every step; SHUTTING_DOWN: last_step steps were simulated, the states of
        // 0..last_step - 1 published; gone: up to the newest step received then (a stopped plant
        // that resumes afterwards does not keep the recording going).
        const int64_t last_step = plant_gone_ && !plant_done ? gone_step_
                                  : plant->last.state() == msg::FINISHED
                                      ? p_.steps - 1
                                      : std::min<int64_t>(plant->last.last_step(), p_.steps) - 1;
        if (finished_at == Clock::time_point{}) finished_at = now;
        const int64_t newest = std::min(newest_k_, last_step);
        if (progress_at_ == Clock::time_point{} || newest != stalled_at_ || last_k_ != scored_at_) {
          progress_at_ = now;
          stalled_at_ = newest;
          scored_at_ = last_k_;
        }
        // A short grace lets late alert updates (acknowledgements) in.
        const bool have_all = last_k_ >= last_step && now - finished_at > 100ms;
        if (have_all || now - progress_at_ > 1s) {
          drain();
          process();
          if (!have_all) flush();
          return write(plant_done && plant->last.state() == msg::FINISHED) ? 0 : 1;
        }
      }
      node_.wait(std::min<std::chrono::nanoseconds>(health_.until_due(now), 20ms));
    }
    drain();
    process();
    flush();
    return write(false) ? 0 : 1;
  }

 private:
  enum Topic { kState, kTruth, kTorque, kResidual, kSignature, kStatus, kDiagnosis, kAlert, kInjected, kHealth };

  // How long the plant may be silent before the recorder gives up on it: far longer than a peer
  // may be before it is lost (a live plant beats every heartbeat period, finished or not), so that
  // only a plant that will not be heard again ends the recording.
  [[nodiscard]] std::chrono::nanoseconds plant_silence_limit() const {
    return std::max<std::chrono::nanoseconds>(kPlantSilenceLimit, 2 * peers_.watch().timeout());
  }
  static constexpr std::chrono::seconds kPlantSilenceLimit{5};

  bool ready() const {
    return dds::Node::matched(state_r_) >= 1 && dds::Node::matched(truth_r_) >= 1 &&
           dds::Node::matched(torque_r_) >= 1 && dds::Node::matched(residual_r_) >= 1 &&
           dds::Node::matched(signature_r_) >= 1 &&
           (status_r_ == nullptr || dds::Node::matched(status_r_) >= 1);
  }

  // The slot of step k for a new sample, or null if k is past. A step more than the ring holds
  // ahead of the last scored one gives up the oldest steps (scored with what they have, or lost):
  // a stream that stopped must not stop the others being recorded.
  Step* slot(int64_t k) {
    if (k <= last_k_) return nullptr;
    if (k > last_k_ + kRing) {
      const int64_t upto = k - kRing;
      const int64_t keep = newest_k_;
      newest_k_ = std::min(newest_k_, upto);
      flush();
      newest_k_ = keep;
      if (last_k_ < upto) last_k_ = upto;
    }
    Step* s = ring_.has(k) ? const_cast<Step*>(ring_.get(k)) : nullptr;
    if (s == nullptr) {
      s = &ring_.put(k);
      s->state = s->truth = s->torque = s->residual = s->signature = s->status = false;
    }
    return s;
  }

  template <typename M, typename T, typename F, typename G>
  void take(fdds::DataReader* r, Topic topic, const char* owner, M& buf, T& tmp, F parse, G store) {
    RejectLog& rejects = rejects_[topic];
    dds::drain_info(r, buf, [&](const M& m, const fdds::SampleInfo& info) {
      record(m, info);
      std::string why = peers_.watch().heard_from(owner, dds::participant_of(info), Clock::now());
      if (why.empty()) why = parse(m, tmp);
      if (!why.empty()) return rejects.reject(m.k(), why);
      Step* s = slot(m.k());
      if (s == nullptr) return rejects.reject(m.k(), "a step from the past");
      newest_k_ = std::max<int64_t>(newest_k_, m.k());
      store(*s, tmp);
    });
  }

  void drain() {
    drain_recorded_only();
    // Injections first: a fault must be known before the steps it affects are scored.
    dds::drain_info(injected_r_, injected_msg_, [&](const msg::InjectionResult& m, const fdds::SampleInfo& info) {
      record(m, info);
      dds::InjectionOutcome o;
      std::string why = peers_.watch().check_source(dds::service::kPlant, dds::participant_of(info));
      if (why.empty()) why = dds::from_msg(m, bounds_, o);
      if (!why.empty()) return rejects_[kInjected].reject(m.onset_step(), why);
      if (!o.applied || !injections_.insert(o.id).second) return;
      eval_.add_fault(o.fault);
      log_->info("fault injected on joint {}: {} from step {}", o.fault.joint + 1,
                 fault_type_name(o.fault.type), o.onset_step);
    });
    take(state_r_, kState, dds::service::kPlant, state_msg_, sample_tmp_,
         [&](const msg::JointState& m, JointSample& x) { return dds::from_msg(m, bounds_, x); },
         [&](Step& s, const JointSample& x) {
           if (s.state) return rejects_[kState].reject(x.k, "a duplicate state");
           if (first_state_ == Clock::time_point{}) first_state_ = Clock::now();
           s.sample = x;
           s.state = true;
         });
    take(truth_r_, kTruth, dds::service::kPlant, truth_msg_, truth_tmp_,
         [&](const msg::PlantTruth& m, PlantTruth& x) { return dds::from_msg(m, bounds_, x); },
         [&](Step& s, const PlantTruth& x) { s.truth_v = x, s.truth = true; });
    take(torque_r_, kTorque, dds::service::kController, torque_msg_, torque_tmp_,
         [&](const msg::TorqueCommand& m, dds::TorqueStep& x) { return dds::from_msg(m, bounds_, x); },
         [&](Step& s, const dds::TorqueStep& x) { s.torque_v = x, s.torque = true; });
    take(residual_r_, kResidual, dds::service::kDetector, residual_msg_, det_tmp_,
         [&](const msg::Residual& m, DetectorResult& x) { return dds::from_msg(m, bounds_, x); },
         [&](Step& s, const DetectorResult& x) { s.det = x, s.residual = true; });
    take(signature_r_, kSignature, dds::service::kIdentifier, signature_msg_, sig_tmp_,
         [&](const msg::FaultSignature& m, Signature& x) { return dds::from_msg(m, bounds_, x, method_); },
         [&](Step& s, const Signature& x) { s.sig = x, s.signature = true; });
    if (status_r_ != nullptr) take(status_r_, kStatus, dds::service::kSupervisor, status_msg_, status_tmp_,
         [&](const msg::SupervisorStatus& m, dds::SupervisorProgress& x) { return dds::from_msg(m, bounds_, x); },
         [&](Step& s, const dds::SupervisorProgress& x) { s.st = x, s.status = true; });
    dds::drain_info(diagnosis_r_, diagnosis_msg_, [&](const msg::FaultDiagnosis& m, const fdds::SampleInfo& info) {
      record(m, info);
      Diagnosis d;
      std::string why = peers_.watch().check_source(dds::service::kSupervisor, dds::participant_of(info));
      if (why.empty()) why = dds::from_msg(m, bounds_, d);  // index < kMaxEvents: index + 1 cannot wrap
      if (!why.empty()) return rejects_[kDiagnosis].reject(m.k(), why);
      const size_t index = m.index();
      if (index >= diagnoses_.size()) {
        diagnoses_.resize(index + 1);
        have_diag_.resize(index + 1, false);
      }
      if (!have_diag_[index]) ++diag_count_;
      have_diag_[index] = true;
      diagnoses_[index] = d;
    });
    dds::drain_info(alert_r_, alert_msg_, [&](const msg::Alert& m, const fdds::SampleInfo& info) {
      record(m, info);
      dds::AlertEvent e;
      std::string why = dds::from_msg(m, bounds_, e);  // its source named and its id in that source's range
      if (why.empty()) why = peers_.watch().check_source(e.source.c_str(), dds::participant_of(info));
      if (!why.empty()) return rejects_[kAlert].reject(m.k(), why);
      const bool is_new = alerts_.count(e.alert.id) == 0;
      if (is_new && e.alert.id <= dds::kControllerAlertBase) ++supervisor_alerts_;
      if (!is_new && e.alert.acknowledged && !alerts_[e.alert.id].alert.acknowledged) {
        log_->info("alert {} acknowledged by {}", e.alert.id, e.acknowledged_by);
      }
      if (is_new) log_->info("alert {} from {}: {}", e.alert.id, e.source, e.alert.text);
      if (e.alert.response_index >= 0) {  // < kMaxEvents (the translator)
        const auto i = static_cast<size_t>(e.alert.response_index);
        if (i >= responses_.size()) {
          responses_.resize(i + 1);
          have_response_.resize(i + 1, false);
        }
        responses_[i] = e.response;
        have_response_[i] = true;
      }
      alerts_[e.alert.id] = std::move(e);
    });
  }

  // Scores every step whose data and preceding events are all here, in order.
  void process() {
    for (;;) {
      const int64_t k = last_k_ + 1;
      const Step* s = ring_.get(k);
      if (s == nullptr || !s->complete(lockstep_)) return;
      if (lockstep_ && (diag_count_ < s->st.diagnoses || supervisor_alerts_ < s->st.alerts)) {
        return;
      }
      score(*s);
    }
  }

  // Stopped early (a service died): scores the steps that have at least the plant's state and
  // truth, with the last torque, residual and signature seen standing in for missing ones, so
  // the report and the trace keep what the arm did to the end.
  // A step with no state or truth at all (lost: the recorder fell more than the streams' history
  // behind) is skipped and counted.
  void flush() {
    int64_t filled = 0, lost = 0;
    while (last_k_ < newest_k_) {
      const int64_t k = last_k_ + 1;
      const Step* s = ring_.get(k);
      if (s == nullptr || !s->state || !s->truth) {
        ring_.erase(k);
        last_k_ = k;
        ++lost;
        continue;
      }
      Step x = *s;
      if (!have_last_) stand_ins(x.sample.k);
      if (!x.torque) x.torque_v = last_.torque_v;
      if (!x.residual) x.det = last_.det;
      if (!x.signature) x.sig = last_.sig;
      x.det.new_detection.fill(false);
      filled += !(s->torque && s->residual && s->signature);
      score(x);
    }
    if (filled > 0) log_->warn("{} steps recorded without every stream", filled);
    if (lost > 0) log_->warn("{} steps lost (never received)", lost);
    filled_ += filled;
    lost_ += lost;
  }

  // Stand-ins for a step missing streams before any step was scored: no torque, no residual, an
  // inactive signature, the trajectory's start as the reference.
  void stand_ins(int64_t k) {
    const Vec zero = Vec::Zero(n_);
    last_.torque_v.cmd.k = k;
    last_.torque_v.cmd.tau = zero;
    last_.torque_v.q_ref = p_.plant.q0;
    last_.det.k = k;
    last_.det.eps = last_.det.dead_zone = zero;
    last_.sig.k = k;
    last_.sig.active = false;
    last_.sig.zeta_hat = last_.sig.zeta_tau = last_.sig.e = zero;
    have_last_ = true;
  }

  void score(const Step& s) {
    const int64_t k = s.sample.k;
    // The responses decided by step k, in order: what the supervisor's history held at k.
    while (scored_responses_.size() < responses_.size() &&
           have_response_[scored_responses_.size()] &&
           responses_[scored_responses_.size()].k <= k) {
      scored_responses_.push_back(responses_[scored_responses_.size()]);
    }
    while (next_diag_ < diagnoses_.size() && have_diag_[next_diag_] &&
           diagnoses_[next_diag_].k <= k) {
      classes_[diagnoses_[next_diag_].joint] = diagnoses_[next_diag_].cls;
      ++next_diag_;
    }
    Reference ref;
    ref.q = s.torque_v.q_ref;
    eval_.add(s.sample, s.truth_v, ref, s.det, s.sig, scored_responses_, s.torque_v.in_force);
    if (trace_) {
      trace_->write({s.sample, s.truth_v, s.torque_v.cmd, s.det, s.sig, classes_.data()});
    }
    last_.torque_v = s.torque_v;
    last_.det = s.det;
    last_.sig = s.sig;
    have_last_ = true;
    ring_.erase(k);
    last_k_ = k;
    last_scored_ = Clock::now();
    if (health_.beat().state() == msg::READY) health_.beat().state(msg::RUNNING);
  }

  bool write(bool complete) {
    health_.beat().state(complete ? msg::FINISHED : msg::SHUTTING_DOWN);
    health_.tick(Clock::now(), true);
    std::vector<Alert> alerts;
    for (const auto& [id, e] : alerts_) alerts.push_back(e.alert);
    std::vector<Response> responses;
    for (size_t i = 0; i < responses_.size() && have_response_[i]; ++i) responses.push_back(responses_[i]);
    std::vector<Diagnosis> diagnoses;
    for (size_t i = 0; i < diagnoses_.size() && have_diag_[i]; ++i) diagnoses.push_back(diagnoses_[i]);
    const double wall =
        first_state_ == Clock::time_point{}
            ? 0.0
            : std::chrono::duration<double>(last_scored_ - first_state_).count();
    Timing timing{wall, (last_k_ + 1) * p_.dt, Json::object()};
    Json& x = timing.extra;
    const auto* plant = peers_.peer(dds::service::kPlant);
    if (plant != nullptr) {
      x["step_period_us"] = {{"p50", plant->last.period_p50_us()},
                             {"p99", plant->last.period_p99_us()},
                             {"max", plant->last.period_max_us()}};
      x["deadline_misses"] = plant->last.deadline_misses();
    } else {
      x["step_period_us"] = nullptr;
      x["deadline_misses"] = nullptr;
    }
    // Complete: every step of the run scored, each with every stream.
    x["complete"] = complete && lost_ == 0 && filled_ == 0 && last_k_ == p_.steps - 1;
    x["steps_filled_in"] = filled_;
    x["steps_lost"] = lost_;
    Json dropped = Json::object();
    for (const char* name : dds::service::kAll) {
      if (name == std::string(dds::service::kRecorder)) {
        dropped[name] = rejected();
      } else if (const auto* peer = peers_.peer(name)) {
        dropped[name] = peer->last.rejected();
      }
    }
    x["inputs_dropped"] = dropped;
    try {
      if (trace_) trace_->finish();
      const Json report = make_report(p_, run_mode_name(p_.mode), last_k_ + 1, eval_,
                                      SupervisorRecord{diagnoses, responses, alerts}, method_, timing);
      const std::string text = report.dump(2) + "\n";
      finish_recording(text);
      if (report_path_.empty()) {
        std::fwrite(text.data(), 1, text.size(), stdout);
      } else {
        write_file_atomically(report_path_, text);
      }
      log_->info("{} report of {} steps written{}{}", complete ? "complete" : "partial", last_k_ + 1,
                 report_path_.empty() ? "" : " to ", report_path_);
      return !recording_failed_;
    } catch (const std::exception& e) {
      log_->error("{}", e.what());
      return false;
    }
  }

  // --record: the recording opened (its configuration and metadata written), and readers of the
  // topics the scoring does not read. A topic that cannot be read (DDS Security permissions that
  // do not grant it) is left out of the recording, with a warning.
  void start_recording(const std::string& path) {
    rec_ = std::make_unique<record::Writer>(
        path, record::run_info(p_, run_mode_name(p_.mode), "wall",
                               record::config_text(service_config(), "rfdi-recorder"), wall_ns()));
    std::string announced = dds::kRecordsPrefix;  // what commands wait for (dds/names.h)
    const auto extra = [&](auto pubsub, const char* topic, const char* profile) {
      try {
        fdds::DataReader* r = node_.reader<decltype(pubsub)>(topic, profile);
        announced += (announced.back() == ':' ? "" : ",") + std::string(topic);
        return r;
      } catch (const dds::DdsError& e) {
        log_->warn("recording without {}: {}", topic, e.what());
        return static_cast<fdds::DataReader*>(nullptr);
      }
    };
    inject_r_ = extra(msg::FaultInjectionPubSubType{}, dds::topic::kInject, dds::profile::kEventReader);
    detection_r_ = extra(msg::FaultDetectionPubSubType{}, dds::topic::kDetection, dds::profile::kEventReader);
    accommodation_r_ = extra(msg::AccommodationCommandPubSubType{}, dds::topic::kAccommodation,
                             dds::profile::kEventReader);
    ack_r_ = extra(msg::AlertAckPubSubType{}, dds::topic::kAck, dds::profile::kEventReader);
    health_r_ = extra(msg::HeartbeatPubSubType{}, dds::topic::kHealth, dds::profile::kHealthReader);
    node_.set_user_data(announced);
    log_->info("recording every topic to {}", path);
  }

  static uint64_t wall_ns() {
    return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                     std::chrono::system_clock::now().time_since_epoch())
                                     .count());
  }

  // One sample into the recording; a write error ends the recording (not the run).
  template <typename M>
  void record(const M& m, const fdds::SampleInfo& info) {
    if (!rec_) return;
    try {
      rec_->write(m, info);
    } catch (const std::exception& e) {
      log_->error("recording stopped: {}", e.what());
      rec_.reset();
      recording_failed_ = true;
    }
  }

  template <typename M>
  void drain_recorded(fdds::DataReader* r, M& buf) {
    if (r != nullptr) dds::drain_info(r, buf, [&](const M& m, const fdds::SampleInfo& info) { record(m, info); });
  }

  void drain_recorded_only() {
    if (!rec_) return;
    drain_recorded(inject_r_, inject_msg_);
    drain_recorded(detection_r_, detection_msg_);
    drain_recorded(accommodation_r_, accommodation_msg_);
    drain_recorded(ack_r_, ack_msg_);
    drain_recorded(health_r_, health_msg_);
  }

  // The report as the recording's last attachment, the summary and the footer; the writer's
  // figures in the log.
  void finish_recording(const std::string& report) {
    if (!rec_) return;
    try {
      drain_recorded_only();
      rec_->finish(report, wall_ns());
      const auto& st = rec_->stats();
      log_->info("recording {}: {} messages in {} chunks, {:.1f} MB; chunk write {:.2f} ms mean, "
                 "{:.2f} ms max",
                 rec_->path(), st.messages, st.chunks, static_cast<double>(st.bytes) / 1e6,
                 st.chunks > 0 ? 1e3 * st.chunk_write_s / static_cast<double>(st.chunks) : 0.0,
                 1e3 * st.chunk_write_max_s);
    } catch (const std::exception& e) {
      log_->error("recording not finished: {}", e.what());
      recording_failed_ = true;
    }
    rec_.reset();
  }

  const SystemParams p_;
  std::shared_ptr<spdlog::logger> log_;
  std::string report_path_;
  dds::WireBounds bounds_;
  dds::Node node_;
  int n_;
  bool lockstep_;
  Evaluator eval_;
  StepRing<Step> ring_;
  fdds::DataReader* state_r_;
  fdds::DataReader* truth_r_;
  fdds::DataReader* torque_r_;
  fdds::DataReader* residual_r_;
  fdds::DataReader* signature_r_;
  fdds::DataReader* status_r_;
  fdds::DataReader* diagnosis_r_;
  fdds::DataReader* alert_r_;
  fdds::DataReader* injected_r_;
  dds::HealthWriter health_;
  dds::HealthMonitor peers_;
  std::array<RejectLog, 10> rejects_;
  [[nodiscard]] uint64_t rejected() const {
    uint64_t n = 0;
    for (const auto& r : rejects_) n += r.count();
    return n;
  }
  std::unique_ptr<TraceWriter> trace_;
  // --record: the recording, and the readers only it needs (null when not recording).
  std::unique_ptr<record::Writer> rec_;
  bool recording_failed_ = false;
  fdds::DataReader* inject_r_ = nullptr;
  fdds::DataReader* detection_r_ = nullptr;
  fdds::DataReader* accommodation_r_ = nullptr;
  fdds::DataReader* ack_r_ = nullptr;
  fdds::DataReader* health_r_ = nullptr;
  msg::FaultInjection inject_msg_;
  msg::FaultDetection detection_msg_;
  msg::AccommodationCommand accommodation_msg_;
  msg::AlertAck ack_msg_;
  msg::Heartbeat health_msg_;
  msg::JointState state_msg_;
  msg::PlantTruth truth_msg_;
  msg::TorqueCommand torque_msg_;
  msg::Residual residual_msg_;
  msg::FaultSignature signature_msg_;
  msg::SupervisorStatus status_msg_;
  msg::FaultDiagnosis diagnosis_msg_;
  msg::Alert alert_msg_;
  msg::InjectionResult injected_msg_;
  std::set<uint64_t> injections_;
  JointSample sample_tmp_;
  PlantTruth truth_tmp_;
  dds::TorqueStep torque_tmp_;
  DetectorResult det_tmp_;
  Signature sig_tmp_;
  dds::SupervisorProgress status_tmp_;
  IdentifierMethod method_ = IdentifierMethod::kSeedObserver;
  std::vector<Diagnosis> diagnoses_;
  std::vector<bool> have_diag_;
  uint32_t diag_count_ = 0;
  size_t next_diag_ = 0;
  std::map<uint64_t, dds::AlertEvent> alerts_;
  uint32_t supervisor_alerts_ = 0;
  std::vector<Response> responses_, scored_responses_;
  std::vector<bool> have_response_;
  std::array<FaultClass, kMaxJoints> classes_{};
  int64_t last_k_ = -1, newest_k_ = -1;
  int64_t filled_ = 0, lost_ = 0;
  Step last_;  // the last scored step's torque, residual and signature
  bool have_last_ = false;
  bool plant_gone_ = false;
  int64_t gone_step_ = -1;  // the newest step received when the plant was taken for gone
  Clock::time_point plant_checked_{};
  Clock::time_point first_state_{}, last_scored_{}, progress_at_{};
  int64_t stalled_at_ = -1, scored_at_ = -1;
};

}  // namespace
}  // namespace rfdi

int main(int argc, char** argv) {
  static std::string report, trace, record;
  return rfdi::service_main(
      argc, argv, rfdi::dds::service::kRecorder,
      [](CLI::App& app) {
        app.add_option("--report", report, "Write the JSON report here (default: stdout)");
        app.add_option("--trace", trace, "Write every step as CSV here");
        app.add_option("--record", record, "Record every topic as MCAP here (written as the run goes)");
      },
      [](const rfdi::SystemParams& p, auto log, CLI::App&) {
        return std::make_unique<rfdi::RecorderService>(p, log, report, trace, record);
      });
}
