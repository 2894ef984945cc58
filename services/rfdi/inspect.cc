#include "services/rfdi/inspect.h"

#include <poll.h>
#include <signal.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/rtps/builtin/data/ReaderProxyData.h>
#include <fastdds/rtps/builtin/data/WriterProxyData.h>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/dds/health.h"
#include "common/dds/names.h"
#include "common/dds/node.h"
#include "common/dds/security.h"
#include "idl/rfdiPubSubTypes.h"

namespace rfdi {
namespace {

using Clock = std::chrono::steady_clock;
using Json = nlohmann::json;
using namespace std::chrono_literals;
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using eprosima::fastrtps::types::ReturnCode_t;

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
void catch_signals() {
  g_stop = 0;
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
}

std::string where(const ConsoleFlags& f) {
  return "on domain " + std::to_string(f.domain) +
         " (profile: " + dds::Node::profile_source(f.profile) + ")";
}

dds::Security security(const ConsoleFlags& f) { return {f.security_dir, f.identity}; }

// Credentials that cannot be read: said before anything starts (exit 2).
bool bad_credentials(const char* cmd, const ConsoleFlags& f) {
  if (f.security_dir.empty()) return false;
  const std::string why = dds::check_security(security(f));
  if (why.empty()) return false;
  std::fprintf(stderr, "rfdi %s: %s\n", cmd, why.c_str());
  return true;
}

// --- rfdi topics -----------------------------------------------------------------------------

std::string guid_text(const rtps::GUID_t& g) {
  std::ostringstream o;
  o << g;
  return o.str();
}

std::string duration_text(const eprosima::fastrtps::Duration_t& d) {
  if (d == eprosima::fastrtps::c_TimeInfinite) return "inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%gms", 1e3 * d.seconds + 1e-6 * d.nanosec);
  return buf;
}

struct Endpoint {
  std::string participant;  // prefix of the endpoint's GUID
  bool writer = false;
  std::string topic, type, reliability, durability, deadline;
};

// Collects discovery as Fast DDS reports it (from its own threads; hence the lock).
class Discovery : public fdds::DomainParticipantListener {
 public:
  void on_participant_discovery(fdds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    std::lock_guard<std::mutex> l(mu_);
    const std::string prefix = guid_text(rtps::GUID_t(info.info.m_guid.guidPrefix, rtps::c_EntityId_Unknown));
    const std::string name = info.info.m_participantName.to_string();
    if (info.status == rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT ||
        info.status == rtps::ParticipantDiscoveryInfo::CHANGED_QOS_PARTICIPANT) {
      names_[prefix] = name.empty() ? "(unnamed, vendor " + vendor(info.info.m_VendorId) + ")" : name;
    } else {
      names_.erase(prefix);
    }
  }
  void on_subscriber_discovery(fdds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    const auto& d = info.info;
    update(d.guid(), info.status == rtps::ReaderDiscoveryInfo::REMOVED_READER,
           Endpoint{participant_of(d.guid()), false, d.topicName().to_string(), d.typeName().to_string(),
                    reliability(d.m_qos.m_reliability.kind), durability(d.m_qos.m_durability.kind),
                    duration_text(d.m_qos.m_deadline.period)});
  }
  void on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    const auto& d = info.info;
    update(d.guid(), info.status == rtps::WriterDiscoveryInfo::REMOVED_WRITER,
           Endpoint{participant_of(d.guid()), true, d.topicName().to_string(), d.typeName().to_string(),
                    reliability(d.m_qos.m_reliability.kind), durability(d.m_qos.m_durability.kind),
                    duration_text(d.m_qos.m_deadline.period)});
  }

  // A copy, names resolved: "rfdi-plant" is shown as "plant".
  std::vector<Endpoint> endpoints() const {
    std::lock_guard<std::mutex> l(mu_);
    std::vector<Endpoint> out;
    for (const auto& [guid, e] : endpoints_) {
      Endpoint c = e;
      auto it = names_.find(e.participant);
      std::string n = it != names_.end() ? it->second : e.participant;
      if (n.rfind("rfdi-", 0) == 0) n = n.substr(5);
      c.participant = n;
      out.push_back(c);
    }
    return out;
  }
  size_t participants() const {
    std::lock_guard<std::mutex> l(mu_);
    return names_.size();
  }
  size_t count() const {
    std::lock_guard<std::mutex> l(mu_);
    return endpoints_.size();
  }

 private:
  static std::string participant_of(const rtps::GUID_t& g) {
    return guid_text(rtps::GUID_t(g.guidPrefix, rtps::c_EntityId_Unknown));
  }
  static std::string vendor(const rtps::VendorId_t& v) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "%u.%u", v[0], v[1]);
    return buf;
  }
  static std::string reliability(fdds::ReliabilityQosPolicyKind k) {
    return k == fdds::RELIABLE_RELIABILITY_QOS ? "reliable" : "best-effort";
  }
  static std::string durability(fdds::DurabilityQosPolicyKind k) {
    switch (k) {
      case fdds::VOLATILE_DURABILITY_QOS: return "volatile";
      case fdds::TRANSIENT_LOCAL_DURABILITY_QOS: return "transient-local";
      case fdds::TRANSIENT_DURABILITY_QOS: return "transient";
      case fdds::PERSISTENT_DURABILITY_QOS: return "persistent";
    }
    return "?";
  }
  void update(const rtps::GUID_t& g, bool removed, Endpoint e) {
    std::lock_guard<std::mutex> l(mu_);
    if (removed) {
      endpoints_.erase(guid_text(g));
    } else {
      endpoints_[guid_text(g)] = std::move(e);
    }
  }

  mutable std::mutex mu_;
  std::map<std::string, std::string> names_;    // participant GUID prefix -> name
  std::map<std::string, Endpoint> endpoints_;  // endpoint GUID -> what it announced
};

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out.empty() ? "-" : out;
}

// The QoS announced by the endpoints of one side, e.g. "reliable volatile" (" deadline 50ms" if one
// is offered); where
// they differ, each distinct one.
std::string qos_text(const std::vector<Endpoint>& eps) {
  std::set<std::string> kinds;
  for (const auto& e : eps) {
    kinds.insert(e.reliability + " " + e.durability +
                 (e.deadline == "inf" ? "" : " deadline " + e.deadline));
  }
  std::vector<std::string> v(kinds.begin(), kinds.end());
  return join(v);
}

}  // namespace

int list_topics(const InspectFlags& f) {
  const ConsoleFlags& c = f.console;
  if (bad_credentials("topics", c)) return 2;
  try {
    dds::Node node("rfdi-topics", c.domain, c.profile, dds::Dispatch::wait_set(), security(c));
    Discovery d;
    node.participant()->set_listener(&d, fdds::StatusMask::none());
    node.enable();
    catch_signals();
    // Discovery settles: wait until nothing new came for a while, at most --wait.
    const auto start = Clock::now();
    size_t seen = 0;
    auto last_news = start;
    while (g_stop == 0 && Clock::now() - start < std::chrono::duration<double>(c.wait_s)) {
      std::this_thread::sleep_for(50ms);
      const size_t n = d.count();
      if (n != seen) {
        seen = n;
        last_news = Clock::now();
      }
      if (seen > 0 && Clock::now() - last_news > 700ms) break;
    }
    node.participant()->set_listener(nullptr);
    const auto eps = d.endpoints();
    if (eps.empty()) {
      std::fprintf(stderr, "rfdi topics: no endpoint %s within %.1f s\n", where(c).c_str(), c.wait_s);
      return 1;
    }
    std::map<std::string, std::vector<Endpoint>> by_topic;
    for (const auto& e : eps) by_topic[e.topic].push_back(e);
    for (const auto& [topic, list] : by_topic) {
      std::vector<std::string> writers, readers, types;
      std::vector<Endpoint> w_eps, r_eps;
      std::set<std::string> type_set;
      for (const auto& e : list) {
        (e.writer ? writers : readers).push_back(e.participant);
        (e.writer ? w_eps : r_eps).push_back(e);
        type_set.insert(e.type);
      }
      std::sort(writers.begin(), writers.end());
      std::sort(readers.begin(), readers.end());
      types.assign(type_set.begin(), type_set.end());
      if (f.json) {
        Json j{{"topic", topic}, {"types", types}, {"writers", writers}, {"readers", readers},
               {"writer_qos", qos_text(w_eps)}, {"reader_qos", qos_text(r_eps)}};
        std::printf("%s\n", j.dump().c_str());
      } else {
        std::printf("%s  [%s]\n  writers: %s  (%s)\n  readers: %s  (%s)\n", topic.c_str(),
                    join(types).c_str(), join(writers).c_str(), qos_text(w_eps).c_str(),
                    join(readers).c_str(), qos_text(r_eps).c_str());
      }
    }
    return 0;
  } catch (const dds::SecurityError& e) {
    std::fprintf(stderr, "rfdi topics: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rfdi topics: %s\n", e.what());
    return 1;
  }
}

// --- rfdi echo -------------------------------------------------------------------------------

namespace {

// A message's fields as JSON: numbers, booleans and their sequences as such, bounded strings as
// text, enums as their number (the IDL's order).
template <typename T>
Json value(const T& v) {
  if constexpr (std::is_enum_v<T>) {
    return static_cast<int>(v);
  } else if constexpr (std::is_arithmetic_v<T>) {
    return v;
  } else if constexpr (std::is_same_v<T, std::string>) {
    return v;
  } else {
    return v.to_string();  // eprosima::fastrtps::fixed_string<N>
  }
}
template <typename T>
Json value(const std::vector<T>& v) {
  Json a = Json::array();
  for (const auto& x : v) a.push_back(value(static_cast<T>(x)));
  return a;
}

#define RFDI_FIELD(f) j[#f] = value(m.f());
#define RFDI_FIELDS(Type, ...)                   \
  Json fields(const msg::Type& m) {              \
    Json j = Json::object();                     \
    RFDI_FOR_EACH(RFDI_FIELD, __VA_ARGS__)       \
    return j;                                    \
  }
// A small for-each over up to 20 arguments.
#define RFDI_FE_1(M, x) M(x)
#define RFDI_FE_2(M, x, ...) M(x) RFDI_FE_1(M, __VA_ARGS__)
#define RFDI_FE_3(M, x, ...) M(x) RFDI_FE_2(M, __VA_ARGS__)
#define RFDI_FE_4(M, x, ...) M(x) RFDI_FE_3(M, __VA_ARGS__)
#define RFDI_FE_5(M, x, ...) M(x) RFDI_FE_4(M, __VA_ARGS__)
#define RFDI_FE_6(M, x, ...) M(x) RFDI_FE_5(M, __VA_ARGS__)
#define RFDI_FE_7(M, x, ...) M(x) RFDI_FE_6(M, __VA_ARGS__)
#define RFDI_FE_8(M, x, ...) M(x) RFDI_FE_7(M, __VA_ARGS__)
#define RFDI_FE_9(M, x, ...) M(x) RFDI_FE_8(M, __VA_ARGS__)
#define RFDI_FE_10(M, x, ...) M(x) RFDI_FE_9(M, __VA_ARGS__)
#define RFDI_FE_11(M, x, ...) M(x) RFDI_FE_10(M, __VA_ARGS__)
#define RFDI_FE_12(M, x, ...) M(x) RFDI_FE_11(M, __VA_ARGS__)
#define RFDI_FE_13(M, x, ...) M(x) RFDI_FE_12(M, __VA_ARGS__)
#define RFDI_FE_14(M, x, ...) M(x) RFDI_FE_13(M, __VA_ARGS__)
#define RFDI_FE_15(M, x, ...) M(x) RFDI_FE_14(M, __VA_ARGS__)
#define RFDI_FE_16(M, x, ...) M(x) RFDI_FE_15(M, __VA_ARGS__)
#define RFDI_FE_17(M, x, ...) M(x) RFDI_FE_16(M, __VA_ARGS__)
#define RFDI_FE_18(M, x, ...) M(x) RFDI_FE_17(M, __VA_ARGS__)
#define RFDI_FE_19(M, x, ...) M(x) RFDI_FE_18(M, __VA_ARGS__)
#define RFDI_FE_20(M, x, ...) M(x) RFDI_FE_19(M, __VA_ARGS__)
#define RFDI_FE_PICK(_1, _2, _3, _4, _5, _6, _7, _8, _9, _10, _11, _12, _13, _14, _15, _16, _17, \
                     _18, _19, _20, NAME, ...)                                                   \
  NAME
#define RFDI_FOR_EACH(M, ...)                                                                     \
  RFDI_FE_PICK(__VA_ARGS__, RFDI_FE_20, RFDI_FE_19, RFDI_FE_18, RFDI_FE_17, RFDI_FE_16,           \
               RFDI_FE_15, RFDI_FE_14, RFDI_FE_13, RFDI_FE_12, RFDI_FE_11, RFDI_FE_10, RFDI_FE_9, \
               RFDI_FE_8, RFDI_FE_7, RFDI_FE_6, RFDI_FE_5, RFDI_FE_4, RFDI_FE_3, RFDI_FE_2,       \
               RFDI_FE_1)                                                                         \
  (M, __VA_ARGS__)

// Every field of every type in idl/rfdi.idl, in its order (a field added there and not here is
// simply not shown; translate_test checks nothing here, echo_test the state and alert types).
RFDI_FIELDS(JointState, k, t, q, dq, tau_applied, braked)
RFDI_FIELDS(PlantTruth, k, t, q, dq, ddq, zeta, zeta_bar, brake_torque, fault_active, held)
RFDI_FIELDS(TorqueCommand, k, tau, brake, power_off, mode, time_scale, q_ref, actions, stop)
RFDI_FIELDS(Residual, k, eps, dead_zone, mu, detected, new_detection)
RFDI_FIELDS(FaultDetection, joint, k, t, dead_zone, mu)
RFDI_FIELDS(FaultSignature, k, active, method, zeta_hat, zeta_tau, e)
RFDI_FIELDS(FaultDiagnosis, index, joint, cls, k, t, confidence, slope, ramp_start, tau_max,
            window_s, tolerance, rms_free, rms_ramp, rms_saturated, t_stat, n_eff, travel,
            candidates, committed)
RFDI_FIELDS(AccommodationCommand, seq, decided_step, apply_step, joint, probe_torque, time_scale, stop, reason)
RFDI_FIELDS(SupervisorStatus, k, diagnoses, alerts, commands)
RFDI_FIELDS(Alert, id, severity, joint, cls, k, t, text, response, applied, acknowledged,
            acknowledged_by, source, response_index, response_joint, response_apply_step,
            response_time_scale, response_provisional)
RFDI_FIELDS(AlertAck, id, who)
RFDI_FIELDS(FaultInjection, id, joint, type, onset_s, slope, tau_max, who)
RFDI_FIELDS(InjectionResult, id, applied, joint, type, onset_s, onset_step, slope, tau_max, reason)
RFDI_FIELDS(Heartbeat, name, pid, host, state, last_step, steps, rejected, deadline_misses,
            period_p50_us, period_p99_us, period_max_us, detail, cpu_s, undecodable, rss_kb)

// Prints one sample: a JSON line, or "field: value" lines ending with "---" (as ros2 topic echo).
void print_sample(const Json& j, bool json) {
  if (json) {
    std::printf("%s\n", j.dump().c_str());
  } else {
    for (auto it = j.begin(); it != j.end(); ++it) {
      std::printf("%s: %s\n", it.key().c_str(), it.value().dump().c_str());
    }
    std::printf("---\n");
  }
  std::fflush(stdout);
}

enum class Kind { kStream, kEvent, kHealth };

template <typename PubSub, typename Msg>
int echo(const InspectFlags& f, const char* topic, Kind kind) {
  const ConsoleFlags& c = f.console;
  dds::Node node("rfdi-echo", c.domain, c.profile, dds::Dispatch::wait_set(), security(c));
  // Streams are watched best-effort (a tool must not hold the system's writers back); events and
  // heartbeats with the services' own QoS (events: transient-local, so a late joiner sees them).
  fdds::DataReader* r =
      kind == Kind::kStream ? node.watching_reader<PubSub>(topic, dds::profile::kStreamReader)
      : kind == Kind::kEvent ? node.reader<PubSub>(topic, dds::profile::kEventReader)
                             : node.reader<PubSub>(topic, dds::profile::kHealthReader);
  node.enable();
  catch_signals();
  const auto start = Clock::now();
  int printed = 0;
  bool matched = false;
  Msg m;
  fdds::SampleInfo info;
  while (g_stop == 0 && (f.count == 0 || printed < f.count)) {
    node.wait(50ms);
    matched = matched || dds::Node::matched(r) > 0;
    while ((f.count == 0 || printed < f.count) && r->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      print_sample(fields(m), f.json);
      ++printed;
    }
    if (printed == 0 && Clock::now() - start > std::chrono::duration<double>(c.wait_s)) {
      std::fprintf(stderr, "rfdi echo: %s %s within %.1f s\n",
                   matched ? "a writer but no sample of" : "no writer of", topic, c.wait_s);
      std::fprintf(stderr, "rfdi echo: looked %s\n", where(c).c_str());
      return 1;
    }
  }
  return 0;
}

struct EchoEntry {
  const char* topic;
  std::function<int(const InspectFlags&)> run;
};

const std::vector<EchoEntry>& echo_table() {
  namespace t = dds::topic;
  static const std::vector<EchoEntry> table = {
      {t::kState, [](const InspectFlags& f) { return echo<msg::JointStatePubSubType, msg::JointState>(f, t::kState, Kind::kStream); }},
      {t::kTruth, [](const InspectFlags& f) { return echo<msg::PlantTruthPubSubType, msg::PlantTruth>(f, t::kTruth, Kind::kStream); }},
      {t::kInject, [](const InspectFlags& f) { return echo<msg::FaultInjectionPubSubType, msg::FaultInjection>(f, t::kInject, Kind::kEvent); }},
      {t::kInjected, [](const InspectFlags& f) { return echo<msg::InjectionResultPubSubType, msg::InjectionResult>(f, t::kInjected, Kind::kEvent); }},
      {t::kTorque, [](const InspectFlags& f) { return echo<msg::TorqueCommandPubSubType, msg::TorqueCommand>(f, t::kTorque, Kind::kStream); }},
      {t::kResidual, [](const InspectFlags& f) { return echo<msg::ResidualPubSubType, msg::Residual>(f, t::kResidual, Kind::kStream); }},
      {t::kDetection, [](const InspectFlags& f) { return echo<msg::FaultDetectionPubSubType, msg::FaultDetection>(f, t::kDetection, Kind::kEvent); }},
      {t::kSignature, [](const InspectFlags& f) { return echo<msg::FaultSignaturePubSubType, msg::FaultSignature>(f, t::kSignature, Kind::kStream); }},
      {t::kDiagnosis, [](const InspectFlags& f) { return echo<msg::FaultDiagnosisPubSubType, msg::FaultDiagnosis>(f, t::kDiagnosis, Kind::kEvent); }},
      {t::kAccommodation, [](const InspectFlags& f) { return echo<msg::AccommodationCommandPubSubType, msg::AccommodationCommand>(f, t::kAccommodation, Kind::kEvent); }},
      {t::kStatus, [](const InspectFlags& f) { return echo<msg::SupervisorStatusPubSubType, msg::SupervisorStatus>(f, t::kStatus, Kind::kStream); }},
      {t::kAlert, [](const InspectFlags& f) { return echo<msg::AlertPubSubType, msg::Alert>(f, t::kAlert, Kind::kEvent); }},
      {t::kAck, [](const InspectFlags& f) { return echo<msg::AlertAckPubSubType, msg::AlertAck>(f, t::kAck, Kind::kEvent); }},
      {t::kHealth, [](const InspectFlags& f) { return echo<msg::HeartbeatPubSubType, msg::Heartbeat>(f, t::kHealth, Kind::kHealth); }},
  };
  return table;
}

}  // namespace

int echo_topic(const InspectFlags& f) {
  if (bad_credentials("echo", f.console)) return 2;
  for (const auto& e : echo_table()) {
    if (f.topic != e.topic) continue;
    try {
      return e.run(f);
    } catch (const dds::SecurityError& x) {
      std::fprintf(stderr, "rfdi echo: %s\n", x.what());
      return 2;
    } catch (const std::exception& x) {
      std::fprintf(stderr, "rfdi echo: %s\n", x.what());
      return 1;
    }
  }
  std::string known;
  for (const auto& e : echo_table()) known += std::string("\n  ") + e.topic;
  std::fprintf(stderr, "rfdi echo: unknown topic '%s'; rfdi's topics are:%s\n", f.topic.c_str(),
               known.c_str());
  return 2;
}

// --- rfdi top --------------------------------------------------------------------------------

namespace {


struct Seen {
  msg::Heartbeat beat;
  Clock::time_point at;
  // The previous refresh's figures, for rates.
  msg::Heartbeat prev;
  Clock::time_point prev_at;
  bool has_prev = false;
};

// The terminal in non-canonical mode for a key press ('q' quits), restored on destruction.
class Keys {
 public:
  Keys() {
    if (isatty(STDIN_FILENO) && tcgetattr(STDIN_FILENO, &saved_) == 0) {
      termios raw = saved_;
      raw.c_lflag &= static_cast<tcflag_t>(~(ICANON | ECHO));
      raw.c_cc[VMIN] = 0;
      raw.c_cc[VTIME] = 0;
      on_ = tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
    }
  }
  ~Keys() {
    if (on_) tcsetattr(STDIN_FILENO, TCSANOW, &saved_);
  }
  bool quit_pressed() const {
    if (!on_) return false;
    pollfd p{STDIN_FILENO, POLLIN, 0};
    char ch = 0;
    return poll(&p, 1, 0) > 0 && read(STDIN_FILENO, &ch, 1) == 1 && (ch == 'q' || ch == 'Q');
  }

 private:
  termios saved_{};
  bool on_ = false;
};

void print_frame(const std::map<std::string, Seen>& seen, Clock::time_point now, bool tty,
                 const std::string& where_text) {
  if (tty) std::printf("\033[H\033[2J");
  std::printf("rfdi top — %zu service(s) %s%s\n", seen.size(), where_text.c_str(),
              tty ? "   (q quits)" : "");
  std::printf("%-11s %-9s %-6s %9s %10s %8s %8s %8s %8s %6s %7s  %s\n", "SERVICE", "STATE", "ALIVE",
              "STEPS/S", "LAST STEP", "REJECTED", "UNDECOD", "MISSES", "P99 US", "CPU%", "RSS MB",
              "PID@HOST");
  for (const auto& [name, s] : seen) {
    const double age = std::chrono::duration<double>(now - s.at).count();
    double rate = 0, cpu = 0;
    if (s.has_prev) {
      const double dt = std::chrono::duration<double>(s.at - s.prev_at).count();
      if (dt > 0) {
        rate = static_cast<double>(s.beat.steps() - s.prev.steps()) / dt;
        cpu = 100.0 * (s.beat.cpu_s() - s.prev.cpu_s()) / dt;
      }
    }
    char alive[16];
    std::snprintf(alive, sizeof alive, "%s", age < 1.0 ? "yes" : "NO");
    std::printf("%-11s %-9s %-6s %9.0f %10lld %8llu %8llu %8llu %8.0f %6.1f %7.1f  %u@%s%s%s\n",
                name.c_str(), dds::service_state_name(s.beat.state()), alive, rate,
                static_cast<long long>(s.beat.last_step()),
                static_cast<unsigned long long>(s.beat.rejected()),
                static_cast<unsigned long long>(s.beat.undecodable()),
                static_cast<unsigned long long>(s.beat.deadline_misses()), s.beat.period_p99_us(),
                cpu, static_cast<double>(s.beat.rss_kb()) / 1024.0, s.beat.pid(),
                s.beat.host().c_str(), s.beat.detail().size() == 0 ? "" : "  ",
                s.beat.detail().c_str());
  }
  if (!tty) std::printf("\n");
  std::fflush(stdout);
}

}  // namespace

int show_top(const InspectFlags& f) {
  const ConsoleFlags& c = f.console;
  if (bad_credentials("top", c)) return 2;
  try {
    dds::Node node("rfdi-top", c.domain, c.profile, dds::Dispatch::wait_set(), security(c));
    auto* r = node.reader<msg::HeartbeatPubSubType>(dds::topic::kHealth, dds::profile::kHealthReader);
    node.enable();
    catch_signals();
    Keys keys;
    const bool tty = isatty(STDOUT_FILENO) != 0;
    std::map<std::string, Seen> seen;
    const auto start = Clock::now();
    auto next_frame = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(f.interval_s));
    int frames = 0;
    msg::Heartbeat m;
    fdds::SampleInfo info;
    while (g_stop == 0 && !keys.quit_pressed()) {
      node.wait(50ms);
      while (r->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        // Shown as it came; a heartbeat that fails the checks is still a heartbeat someone sent.
        Seen& s = seen[m.name().to_string()];
        s.beat = m;
        s.at = Clock::now();
      }
      const auto now = Clock::now();
      if (now < next_frame) continue;
      next_frame = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(f.interval_s));
      if (seen.empty()) {
        if (now - start > std::chrono::duration<double>(c.wait_s)) {
          std::fprintf(stderr, "rfdi top: no heartbeat %s within %.1f s\n", where(c).c_str(), c.wait_s);
          return 1;
        }
        continue;
      }
      print_frame(seen, now, tty, where(c));
      for (auto& [name, s] : seen) {
        s.prev = s.beat;
        s.prev_at = s.at;
        s.has_prev = true;
      }
      if (f.count > 0 && ++frames >= f.count) break;
    }
    return 0;
  } catch (const dds::SecurityError& e) {
    std::fprintf(stderr, "rfdi top: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rfdi top: %s\n", e.what());
    return 1;
  }
}

InspectCommands add_inspect_commands(CLI::App& app, InspectFlags& f) {
  InspectCommands c;
  c.topics = app.add_subcommand("topics", "List the topics seen in discovery: type, writers, readers, QoS");
  c.echo = app.add_subcommand("echo", "Print the samples of a topic");
  c.top = app.add_subcommand("top", "Every service from its heartbeats, refreshed in place");
  for (auto* s : {c.topics, c.echo, c.top}) {
    s->add_option("--domain", f.console.domain, "DDS domain id")->check(CLI::Range(0, 232));
    s->add_option("--profile", f.console.profile,
                  "Fast DDS XML profile file (default: the built-in deploy/dds/local.xml)")
        ->check(CLI::ExistingFile);
    s->add_option("--wait", f.console.wait_s, "Seconds to wait for discovery or a first sample")
        ->check(CLI::PositiveNumber);
    s->add_option("--secure", f.console.security_dir, "DDS Security credentials directory");
    s->add_option("--identity", f.console.identity,
                  "Whose credentials in the --secure directory (default: operator)");
  }
  c.topics->add_flag("--json", f.json, "One JSON object per topic");
  c.echo->add_option("topic", f.topic, "Topic name, e.g. rfdi/plant/state")->required();
  c.echo->add_option("--count,-n", f.count, "Stop after N samples (default: until Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  c.echo->add_flag("--json", f.json, "One JSON object per sample");
  c.top->add_option("--count,-n", f.count, "Stop after N refreshes (default: until q or Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  c.top->add_option("--interval", f.interval_s, "Seconds between refreshes")
      ->check(CLI::Range(0.05, 3600.0));
  return c;
}

}  // namespace rfdi
