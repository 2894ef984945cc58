#include "common/record/replay_reader.h"

#include <algorithm>
#include <set>

#include "common/dds/translate.h"
#include "common/record/recording.h"

namespace rfdi::record {

RecordingInfo read_info(const std::string& path) {
  RecordingInfo in;
  in.path = path;
  in.scan = mcap::scan_file(path);
  for (const auto& a : in.scan.attachments) {
    if (a.name == "config.pbtxt" && !in.has_config) {
      in.has_config = true;
      in.config_text = a.data;
    } else if (a.name == "report.json") {
      in.has_report = true;
      in.report_json = a.data;
    }
  }
  for (const auto& m : in.scan.metadata) {
    if (m.name == "rfdi") in.meta = m.values;
  }
  in.rfdi = true;
  for (const auto& c : channel_specs()) in.rfdi = in.rfdi && find_channel(in.scan, c.id) != nullptr;
  return in;
}

namespace {

// A step as its samples come in.
struct Partial {
  bool state = false, truth = false, torque = false;
  RecordedStep r;
};
// What a replay needs of a step, and all a recording holds of it.
bool needed(const Partial& s) { return s.state && s.truth && s.torque; }
bool whole(const Partial& s) { return needed(s) && s.r.has_residual && s.r.has_signature; }

// Assembles the steps and hands them over in order (replay_reader.h says when).
class Assembler {
 public:
  static constexpr size_t kWindow = 8192;  // steps held at most before the oldest goes as it is

  Assembler(const SystemParams& p, StepsRead& out,
            const std::function<void(const RecordedStep&)>& on_step)
      : out_(out), on_step_(on_step), n_(static_cast<int>(p.plant.q0.size())) {
    // Stand-ins before any step came (as the recorder's): no torque, the trajectory's start.
    last_.cmd.tau = Vec::Zero(n_);
    last_.q_ref = p.plant.q0;
    last_.truth.q = last_.truth.dq = last_.truth.ddq = last_.truth.zeta = last_.truth.zeta_bar =
        last_.truth.brake_torque = Vec::Zero(n_);
  }

  // The slot of step k, or nullptr if k was handed over already (a late sample).
  Partial* slot(int64_t k) {
    if (k <= done_k_) return nullptr;
    return &pending_[k];
  }

  // Step k may be whole now (every stream, those compared with included): then it and every
  // step before it go.
  void maybe_flush(int64_t k) {
    const auto it = pending_.find(k);
    if (it == pending_.end() || !whole(it->second)) {
      if (pending_.size() > kWindow) flush_to(pending_.begin()->first);
      return;
    }
    flush_to(k);
  }

  // The end of the recording: the rest goes with stand-ins (whole file), or up to the last step
  // with a state, truth and torque (a cut file; the rest is cut off).
  void finish(bool whole_file) {
    if (whole_file && !pending_.empty()) {
      flush_to(pending_.rbegin()->first);
      return;
    }
    int64_t last = -1;
    for (const auto& [k, s] : pending_) {
      if (needed(s)) last = k;
    }
    if (last >= 0) flush_to(last);
    for (const auto& [k, s] : pending_) out_.cut_off += s.state;
    pending_.clear();
  }

 private:
  void flush_to(int64_t k) {
    while (!pending_.empty() && pending_.begin()->first <= k) {
      auto node = pending_.extract(pending_.begin());
      Partial& s = node.mapped();
      done_k_ = node.key();
      if (!s.state) {
        ++out_.lost;
        continue;
      }
      if (!s.truth || !s.torque) ++out_.filled_in;
      if (!s.truth) {
        const int64_t kk = s.r.sample.k;
        s.r.truth = last_.truth;
        s.r.truth.k = kk;
      }
      if (!s.torque) {
        s.r.cmd = last_.cmd;
        s.r.cmd.k = s.r.sample.k;
        s.r.q_ref = last_.q_ref;
        s.r.in_force = last_.in_force;
      }
      last_.truth = s.r.truth;
      last_.cmd = s.r.cmd;
      last_.q_ref = s.r.q_ref;
      last_.in_force = s.r.in_force;
      bool fault = false;
      for (int i = 0; i < n_; ++i) fault = fault || s.r.truth.fault_active[i];
      out_.fault_steps += fault;
      ++out_.steps;
      on_step_(s.r);
    }
  }

  StepsRead& out_;
  const std::function<void(const RecordedStep&)>& on_step_;
  int n_;
  std::map<int64_t, Partial> pending_;
  int64_t done_k_ = -1;
  RecordedStep last_;
};

}  // namespace

StepsRead read_steps(const std::string& path, const SystemParams& p, bool whole,
                     const std::function<void(const FaultSpec&)>& on_fault,
                     const std::function<void(const RecordedStep&)>& on_step) {
  StepsRead out;
  Assembler a(p, out, on_step);
  const dds::WireBounds b{static_cast<int>(p.plant.q0.size()), p.steps};
  std::set<uint64_t> injections;
  std::map<uint32_t, IssuedCommand> commands;
  // One sample of a step stream: decoded, checked against the run's bounds, stored in its step.
  msg::JointState state;
  msg::PlantTruth truth;
  msg::TorqueCommand torque;
  msg::Residual residual;
  msg::FaultSignature signature;
  JointSample sample;
  PlantTruth truth_v;
  dds::TorqueStep torque_v;
  DetectorResult det_v;
  Signature sig_v;
  const auto take = [&](const mcap::MessageView& v, auto& m, auto& x, auto parse, auto store) {
    if (!decode(v, m) || !parse(m, x).empty()) {
      ++out.rejected;
      return;
    }
    const int64_t k = m.k();
    Partial* s = a.slot(k);
    if (s == nullptr) {
      ++out.late;
      return;
    }
    if (!store(*s, x)) {
      ++out.duplicates;
      return;
    }
    a.maybe_flush(k);
  };
  const auto ch = [](Channel c) { return static_cast<uint16_t>(c); };
  const mcap::Scan scan = mcap::scan_file(path, [&](const mcap::MessageView& v) {
    if (v.channel == ch(Channel::kState)) {
      take(v, state, sample, [&](const auto& m, auto& x) { return dds::from_msg(m, b, x); },
           [](Partial& s, const JointSample& x) {
             if (s.state) return false;
             s.r.sample = x;
             return s.state = true;
           });
    } else if (v.channel == ch(Channel::kTruth)) {
      take(v, truth, truth_v, [&](const auto& m, auto& x) { return dds::from_msg(m, b, x); },
           [](Partial& s, const PlantTruth& x) {
             if (s.truth) return false;
             s.r.truth = x;
             return s.truth = true;
           });
    } else if (v.channel == ch(Channel::kTorque)) {
      take(v, torque, torque_v, [&](const auto& m, auto& x) { return dds::from_msg(m, b, x); },
           [](Partial& s, const dds::TorqueStep& x) {
             if (s.torque) return false;
             s.r.cmd = x.cmd;
             s.r.q_ref = x.q_ref;
             s.r.in_force = x.in_force;
             return s.torque = true;
           });
    } else if (v.channel == ch(Channel::kResidual)) {
      take(v, residual, det_v, [&](const auto& m, auto& x) { return dds::from_msg(m, b, x); },
           [](Partial& s, const DetectorResult& x) {
             if (s.r.has_residual) return false;
             s.r.eps = x.eps;
             return s.r.has_residual = true;
           });
    } else if (v.channel == ch(Channel::kSignature)) {
      IdentifierMethod method{};
      take(v, signature, sig_v,
           [&](const auto& m, auto& x) { return dds::from_msg(m, b, x, method); },
           [](Partial& s, const Signature& x) {
             if (s.r.has_signature) return false;
             s.r.signature = x;
             return s.r.has_signature = true;
           });
    } else if (v.channel == ch(Channel::kInjected)) {
      msg::InjectionResult m;
      dds::InjectionOutcome o;
      if (!decode(v, m) || !dds::from_msg(m, b, o).empty()) {
        ++out.rejected;
        return;
      }
      if (!o.applied || !injections.insert(o.id).second) return;
      out.injected.push_back(o.fault);
      on_fault(o.fault);
    } else if (v.channel == ch(Channel::kAccommodation)) {
      msg::AccommodationCommand m;
      dds::AccommodationEvent e;
      if (!decode(v, m) || !dds::from_msg(m, b, e).empty()) {
        ++out.rejected;
        return;
      }
      // A repeated number is the same command again (a transient-local history).
      commands.emplace(e.seq, IssuedCommand{e.seq, e.decided_step, e.cmd});
    } else if (v.channel == ch(Channel::kAck)) {
      msg::AlertAck m;
      dds::AckEvent e;
      if (!decode(v, m) || !dds::from_msg(m, b, e).empty()) {
        ++out.rejected;
        return;
      }
      out.acks.push_back(e.id);
    }
  });
  a.finish(whole && scan.complete);
  for (const auto& [seq, c] : commands) out.commands.push_back(c);
  return out;
}

}  // namespace rfdi::record
