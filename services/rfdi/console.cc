#include "services/rfdi/console.h"

#include <signal.h>
#include <unistd.h>

#include <pwd.h>

#include <chrono>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/rtps/builtin/data/ReaderProxyData.h>
#include <fastdds/rtps/builtin/data/WriterProxyData.h>
#include <map>
#include <mutex>
#include <random>
#include <set>

#include "common/config/config.h"
#include "common/dds/names.h"
#include "common/dds/node.h"
#include "common/dds/security.h"
#include "common/dds/translate.h"
#include "idl/rfdiPubSubTypes.h"
#include "services/common/service.h"

namespace rfdi {
namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

// "on domain N (profile P)": said whenever nothing answered, so a user on the wrong domain or
// transport sees which were used.
std::string where(const ConsoleFlags& f) {
  return "on domain " + std::to_string(f.domain) + " (profile: " + dds::Node::profile_source(f.profile, !f.security_dir.empty()) + ")";
}

dds::Security security(const ConsoleFlags& f) { return {f.security_dir, f.identity}; }

// Credentials that cannot be read are bad input (exit 2), said before anything starts; "" if
// fine or none asked for.
std::string bad_credentials(const ConsoleFlags& f) {
  return f.security_dir.empty() ? "" : dds::check_security(security(f));
}

void print_alert(const dds::AlertEvent& e, bool update) {
  const Alert& a = e.alert;
  std::string joint = a.joint < 0 ? "arm" : "joint " + std::to_string(a.joint + 1);
  std::string ack = a.acknowledged ? "acknowledged by " + e.acknowledged_by : "unacknowledged";
  std::printf("%s#%-4llu %-8s %-8s t=%9.3f s  %-15s %s %s  [%s]  (%s)\n  %s\n", update ? "~ " : "",
              static_cast<unsigned long long>(a.id), std::string(severity_name(a.severity)).c_str(),
              joint.c_str(), a.t, std::string(fault_class_name(a.cls)).c_str(),
              std::string(action_name(a.response)).c_str(), a.applied ? "applied" : "advised",
              ack.c_str(), e.source.c_str(), a.text.c_str());
  std::fflush(stdout);
}

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

}  // namespace

int show_alerts(const ConsoleFlags& f) {
  if (const std::string why = bad_credentials(f); !why.empty()) {
    std::fprintf(stderr, "rfdi alerts: %s\n", why.c_str());
    return 2;
  }
  try {
    dds::Node node("rfdi-alerts", f.domain, f.profile, dds::Dispatch::wait_set(), security(f));
    auto* r = node.reader<msg::AlertPubSubType>(dds::topic::kAlert, dds::profile::kEventReader);
    node.enable();
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    std::map<uint64_t, dds::AlertEvent> seen;
    msg::Alert buf;
    const auto start = Clock::now();
    Clock::time_point matched_at{}, last_news{};
    int rejected = 0, matched = 0;
    while (g_stop == 0) {
      node.wait(50ms);
      dds::drain(r, buf, [&](const msg::Alert& m) {
        last_news = Clock::now();
        dds::AlertEvent e;
        if (!dds::from_msg(m, kMaxJoints, e).empty()) {
          ++rejected;
          return;
        }
        auto it = seen.find(e.alert.id);
        const bool update = it != seen.end();
        if (!f.follow && update) {
          it->second = e;
          return;
        }
        if (f.follow) print_alert(e, update);
        seen[e.alert.id] = e;
      });
      const auto now = Clock::now();
      const int m = dds::Node::matched(r);
      if (m != matched) {
        matched = m;
        last_news = now;
        if (matched_at == Clock::time_point{}) matched_at = now;
      }
      if (f.follow) continue;
      // Without --follow: the history the publishers hold, then exit. Done when every
      // publisher of a whole system has matched and nothing new came for 0.5 s; with fewer
      // (one of them is gone), after 2 s of quiet. Secured, four times as long: the writer's
      // side of a match, after which it sends its history, may complete seconds after the
      // reader's (each side waits for the other's key exchange).
      const int slow = f.security_dir.empty() ? 1 : 4;
      if (matched_at != Clock::time_point{}) {
        const auto quiet = now - last_news;
        if ((matched >= dds::writers::kAlert && quiet > slow * 500ms) || quiet > slow * 2s) break;
        if (now - matched_at > std::chrono::duration<double>(f.wait_s) + slow * 2s) break;
      } else if (now - start > std::chrono::duration<double>(f.wait_s)) {
        break;
      }
    }
    if (!f.follow) {
      if (matched_at == Clock::time_point{}) {
        std::fprintf(stderr, "rfdi alerts: no alert publisher %s within %.1f s\n",
                     where(f).c_str(), f.wait_s);
        return 1;
      }
      for (const auto& [id, e] : seen) print_alert(e, false);
      if (seen.empty()) std::printf("no alerts\n");
    }
    if (rejected > 0) std::fprintf(stderr, "rfdi alerts: %d malformed alert(s) ignored\n", rejected);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rfdi alerts: %s\n", e.what());
    return 1;
  }
}

namespace {

std::string user_or(const std::string& who) {
  if (!who.empty()) return who;
  const passwd* pw = getpwuid(getuid());
  return pw != nullptr ? pw->pw_name : "operator";
}

// Before a command's writer goes: a recorder (rfdi run --record) reads the injections and the
// acknowledgements too, and may match later than the service that answered (under DDS Security
// each match waits for its key exchange, one reader after another). The samples are
// transient-local, so a reader that matches while the writer lives still gets them. Discovery
// says whom to wait for: a recording recorder names the topics it records in its participant's
// user data (dds::kRecordsPrefix), announced before any of its endpoints; its reader of the
// command's topic is then awaited until discovered, and every discovered reader until matched.
// A recorder that is not recording names nothing, so nothing is waited for.
class ReadersOfTopic : public fdds::DomainParticipantListener {
 public:
  explicit ReadersOfTopic(std::string topic) : topic_(std::move(topic)) {}

  void on_participant_discovery(fdds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    std::lock_guard<std::mutex> l(mu_);
    const rtps::GuidPrefix_t prefix = info.info.m_guid.guidPrefix;
    if (info.status == rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT ||
        info.status == rtps::ParticipantDiscoveryInfo::CHANGED_QOS_PARTICIPANT) {
      const auto& bytes = info.info.m_userData.data_vec();
      if (records(std::string(bytes.begin(), bytes.end()))) recorders_.insert(prefix);
    } else {  // removed, dropped, or not allowed in
      recorders_.erase(prefix);
      for (auto it = readers_.begin(); it != readers_.end();) {
        it = it->guidPrefix == prefix ? readers_.erase(it) : std::next(it);
      }
    }
  }
  void on_subscriber_discovery(fdds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    if (info.info.topicName().to_string() != topic_) return;
    std::lock_guard<std::mutex> l(mu_);
    if (info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER) {
      readers_.erase(info.info.guid());
    } else if (info.status == rtps::ReaderDiscoveryInfo::DISCOVERED_READER) {
      readers_.insert(info.info.guid());
    }
  }

  // True when the reader of every recorder that records the topic has been discovered, and
  // the writer has matched as many readers as have been.
  [[nodiscard]] bool settled(int matched) const {
    std::lock_guard<std::mutex> l(mu_);
    for (const auto& prefix : recorders_) {
      const auto it = readers_.lower_bound(rtps::GUID_t(prefix, rtps::EntityId_t()));
      if (it == readers_.end() || it->guidPrefix != prefix) return false;
    }
    return matched >= static_cast<int>(readers_.size());
  }
  [[nodiscard]] const std::string& topic() const { return topic_; }

 private:
  // Whether participant user data `u` names this topic among those recorded.
  [[nodiscard]] bool records(const std::string& u) const {
    const std::string prefix = dds::kRecordsPrefix;
    if (u.rfind(prefix, 0) != 0) return false;
    std::string list = "," + u.substr(prefix.size()) + ",";
    return list.find("," + topic_ + ",") != std::string::npos;
  }

  const std::string topic_;
  mutable std::mutex mu_;
  std::set<rtps::GuidPrefix_t> recorders_;  // recording this topic
  std::set<rtps::GUID_t> readers_;          // of this topic, discovered
};

// Waits, at most 5 s (secured, a recorder's match took more than 1 s in one suite run of three),
// until discovery is settled, then at most 2 s for every matched reader to acknowledge.
// Discovery is not settled before every participant has announced itself at least once: the
// answering service may answer before the others' announcements came (seen secured), and each
// participant announces itself every lease-announcement period, so 1.5 of them after `started`.
void let_the_recorder_have_it(dds::Node& node, eprosima::fastdds::dds::DataWriter* w,
                              const ReadersOfTopic& readers, const char* command, Clock::time_point started) {
  std::fflush(stdout);  // the answer first
  const auto& period = node.participant()->get_qos().wire_protocol().builtin.discovery_config
                           .leaseDuration_announcementperiod;
  const auto announced =
      started + std::min<std::chrono::nanoseconds>(std::chrono::nanoseconds(period.to_ns() / 2 * 3), 5s);
  while (Clock::now() < announced) node.wait(announced - Clock::now());
  const auto until = Clock::now() + 5s;
  while (!readers.settled(dds::Node::matched(w))) {
    if (Clock::now() >= until) {
      std::fprintf(stderr, "rfdi %s: a reader of %s (a recorder?) did not match within 5 s; a recording may miss this\n",
                   command, readers.topic().c_str());
      break;
    }
    node.wait(20ms);
  }
  if (w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0)) != ReturnCode_t::RETCODE_OK) {
    std::fprintf(stderr, "rfdi %s: not every reader of %s acknowledged within 2 s; a recording may miss this\n",
                 command, readers.topic().c_str());
  }
}

// Listens to the discovery of `node`'s participant for as long as it lives.
class Listening {
 public:
  Listening(dds::Node& node, fdds::DomainParticipantListener* l) : node_(node) {
    node_.participant()->set_listener(l, fdds::StatusMask::none());
  }
  ~Listening() { node_.participant()->set_listener(nullptr); }
  Listening(const Listening&) = delete;
  Listening& operator=(const Listening&) = delete;

 private:
  dds::Node& node_;
};

}  // namespace

int inject_fault(const ConsoleFlags& f) {
  FaultSpec fault;
  try {
    // The spec's defaults (slope, tau_max) and its checks are the configuration's own.
    ConfigBuilder b;
    for (const auto& c : f.configs) b.add_file(c);
    b.add_fault(f.fault);
    const SystemParams p = b.build();
    fault = p.plant.faults.at(0);
    if (!b.config().faults(0).has_onset_s()) fault.onset_s = 0;  // none given: the next step
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rfdi inject: %s\n", e.what());
    return 2;
  }
  if (const std::string why = bad_credentials(f); !why.empty()) {
    std::fprintf(stderr, "rfdi inject: %s\n", why.c_str());
    return 2;
  }
  try {
    ReadersOfTopic readers(dds::topic::kInject);
    dds::Node node("rfdi-inject", f.domain, f.profile, dds::Dispatch::wait_set(), security(f));
    auto* w = node.writer<msg::FaultInjectionPubSubType>(dds::topic::kInject, dds::profile::kEventWriter);
    auto* r = node.reader<msg::InjectionResultPubSubType>(dds::topic::kInjected, dds::profile::kEventReader);
    const Listening listening(node, &readers);
    node.enable();
    const std::string who = user_or(f.who);
    const uint64_t id = std::random_device{}() | (static_cast<uint64_t>(std::random_device{}()) << 32);
    msg::FaultInjection m;
    dds::to_msg(fault, id, who, m);
    msg::InjectionResult buf;
    bool sent = false;
    const auto start = Clock::now();
    while (Clock::now() - start < std::chrono::duration<double>(f.wait_s + 2.0)) {
      node.wait(50ms);
      int status = -1;
      dds::drain(r, buf, [&](const msg::InjectionResult& res) {
        if (res.id() != id) return;
        dds::InjectionOutcome o;
        const std::string why = dds::from_msg(res, kMaxJoints, o);
        if (!why.empty()) {
          std::fprintf(stderr, "rfdi inject: a malformed answer from the plant: %s\n", why.c_str());
          status = 1;
        } else if (o.applied) {
          std::printf("fault injected: joint %d %s from step %lld (t = %.3f s)\n", o.fault.joint + 1,
                      std::string(fault_type_name(o.fault.type)).c_str(),
                      static_cast<long long>(o.onset_step), o.fault.onset_s);
          status = 0;
        } else {
          std::fprintf(stderr, "rfdi inject: the plant refused it: %s\n", o.reason.c_str());
          status = 1;
        }
      });
      if (status >= 0) {
        let_the_recorder_have_it(node, w, readers, "inject", start);
        return status;
      }
      if (!sent && dds::Node::matched(w) > 0) {
        w->write(&m);
        sent = true;
      }
    }
    std::fprintf(stderr, "rfdi inject: %s %s\n",
                 sent ? "no answer from the plant" : "no plant", where(f).c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rfdi inject: %s\n", e.what());
    return 1;
  }
}

int acknowledge_alert(const ConsoleFlags& f) {
  if (const std::string why = bad_credentials(f); !why.empty()) {
    std::fprintf(stderr, "rfdi ack: %s\n", why.c_str());
    return 2;
  }
  try {
    ReadersOfTopic readers(dds::topic::kAck);
    dds::Node node("rfdi-ack", f.domain, f.profile, dds::Dispatch::wait_set(), security(f));
    auto* r = node.reader<msg::AlertPubSubType>(dds::topic::kAlert, dds::profile::kEventReader);
    auto* w = node.writer<msg::AlertAckPubSubType>(dds::topic::kAck, dds::profile::kEventWriter);
    const Listening listening(node, &readers);
    node.enable();
    std::string who = f.who;
    if (who.empty()) {
      const passwd* pw = getpwuid(getuid());
      who = pw != nullptr ? pw->pw_name : "operator";
    }
    msg::AlertAck ack;
    ack.id(f.id);
    ack.who(who.substr(0, 63));
    msg::Alert buf;
    bool sent = false, exists = false;
    const auto start = Clock::now();
    while (Clock::now() - start < std::chrono::duration<double>(f.wait_s + 2.0)) {
      node.wait(50ms);
      bool confirmed = false;
      dds::drain(r, buf, [&](const msg::Alert& m) {
        if (m.id() != f.id) return;
        exists = true;
        if (m.acknowledged()) confirmed = true;
      });
      if (confirmed) {
        std::printf("alert %llu acknowledged by %s\n", static_cast<unsigned long long>(f.id),
                    who.c_str());
        let_the_recorder_have_it(node, w, readers, "ack", start);
        return 0;
      }
      if (!sent && dds::Node::matched(w) > 0) {
        w->write(&ack);
        sent = true;
      }
    }
    std::fprintf(stderr, "rfdi ack: alert %llu %s %s\n", static_cast<unsigned long long>(f.id),
                 !sent    ? "not acknowledged: no supervisor"
                 : exists ? "not confirmed acknowledged by the supervisor"
                          : "not found (no such alert)",
                 where(f).c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rfdi ack: %s\n", e.what());
    return 1;
  }
}


}  // namespace rfdi
