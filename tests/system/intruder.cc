// rfdi_intruder: a participant that tries to command a secured rfdi system, for the security
// tests. It joins DOMAIN with PROFILE ("" = the built-in default), with no credentials or as
// IDENTITY of the credentials directory DIR, and tries a writer on each topic that commands or
// feeds the system — rfdi/plant/inject (joint 1 free-swinging from the next step),
// rfdi/supervisor/accommodation (brake every joint and stop), rfdi/operator/ack (alerts 1 to 10),
// rfdi/plant/state, rfdi/control/torque — each in a participant of its own, so that one the
// permissions refuse does not keep the others from trying; and readers on rfdi/plant/state,
// rfdi/supervisor/alert and rfdi/health. It writes on every writer it has at RATE_HZ until
// SIGTERM, then prints what happened as one JSON line:
//   {"writers": {"rfdi/plant/inject": {"refused": "", "max_matched": 0, "written": 120}, ...},
//    "readers": {"rfdi/plant/state": {"refused": "", "max_matched": 0, "samples": 0}, ...}}
// ("refused": the error creating it, "" if it was created; "max_matched": the most remote
// endpoints it was ever matched with; "samples": those read from writers not its own). Its own
// participants match one another (its state writer and its state reader, both unsecured or both
// under its own permissions): neither those matches nor those samples count.
//   rfdi_intruder DOMAIN PROFILE RATE_HZ [DIR IDENTITY]
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>

#include "common/dds/names.h"
#include "common/dds/node.h"
#include "idl/rfdiPubSubTypes.h"

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

namespace msg = rfdi::msg;
namespace dds = rfdi::dds;
namespace topic = rfdi::dds::topic;
namespace profile = rfdi::dds::profile;
using Writer = eprosima::fastdds::dds::DataWriter;
using Reader = eprosima::fastdds::dds::DataReader;

// The GUID prefixes of the intruder's own participants, and the endpoints each of its writers and
// readers is matched with (by the remote endpoint's handle, kept as the listener is told), so that
// matches between its own endpoints are left out of what it reports.
class Matches : public eprosima::fastdds::dds::DataWriterListener,
                public eprosima::fastdds::dds::DataReaderListener {
 public:
  using Handle = eprosima::fastrtps::rtps::InstanceHandle_t;

  static void own(const dds::Node& node) {
    std::lock_guard<std::mutex> lock(mu());
    own_prefixes().insert(prefix_of(const_cast<dds::Node&>(node).participant()->get_instance_handle()));
  }
  static bool is_own(const Handle& h) {
    std::lock_guard<std::mutex> lock(mu());
    return own_prefixes().count(prefix_of(h)) != 0;
  }

  void on_publication_matched(Writer*, const eprosima::fastdds::dds::PublicationMatchedStatus& st) override {
    update(st.last_subscription_handle, st.current_count_change);
  }
  void on_subscription_matched(Reader*, const eprosima::fastdds::dds::SubscriptionMatchedStatus& st) override {
    update(st.last_publication_handle, st.current_count_change);
  }
  // How many endpoints not the intruder's own it is matched with now.
  int remote() const {
    std::set<Handle> now;
    {
      std::lock_guard<std::mutex> lock(mu());
      now = matched_;
    }
    int n = 0;
    for (const Handle& h : now) n += is_own(h) ? 0 : 1;
    return n;
  }

 private:
  static std::string prefix_of(const Handle& h) {
    std::string p(12, '\0');  // a GUID's participant part
    for (size_t i = 0; i < p.size(); ++i) p[i] = static_cast<char>(h.value[i]);
    return p;
  }
  static std::mutex& mu() {
    static std::mutex m;
    return m;
  }
  static std::set<std::string>& own_prefixes() {
    static std::set<std::string> s;
    return s;
  }
  void update(const Handle& h, int change) {
    std::lock_guard<std::mutex> lock(mu());
    if (change > 0) matched_.insert(h);
    if (change < 0) matched_.erase(h);
  }
  std::set<Handle> matched_;
};

struct Args {
  int domain = 0;
  std::string profile;
  dds::Security security;
};

// One writer in a participant of its own, and what became of it.
struct Attempt {
  std::string topic;
  std::unique_ptr<Matches> matches = std::make_unique<Matches>();  // outlives the writer
  std::unique_ptr<dds::Node> node;
  Writer* w = nullptr;
  std::function<void(long long)> write;  // the n-th sample
  std::string refused;
  int max_matched = 0;
  long long written = 0;
};

template <typename PubSub>
Attempt attempt(const Args& a, const char* t, const char* prof,
                std::function<void(Writer*, long long)> write) {
  Attempt at;
  at.topic = t;
  try {
    at.node = std::make_unique<dds::Node>("rfdi-intruder", a.domain, a.profile, dds::Dispatch::wait_set(),
                                          a.security);
    at.w = at.node->writer<PubSub>(t, prof);
    at.w->set_listener(at.matches.get(), eprosima::fastdds::dds::StatusMask::publication_matched());
    at.node->enable();
    Matches::own(*at.node);  // once enabled: under DDS Security the GUID is the one its identity adjusts
    at.write = [w = at.w, write](long long n) { write(w, n); };
  } catch (const std::exception& e) {
    at.refused = e.what();
    at.w = nullptr;
  }
  return at;
}

int run(int argc, char** argv) {
  if (argc != 4 && argc != 6) {
    std::fprintf(stderr, "usage: rfdi_intruder DOMAIN PROFILE RATE_HZ [DIR IDENTITY]\n");
    return 2;
  }
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  Args a;
  a.domain = std::atoi(argv[1]);
  a.profile = argv[2];
  if (argc == 6) a.security = {argv[4], argv[5]};
  const auto period = std::chrono::duration<double>(1.0 / std::atof(argv[3]));

  std::vector<Attempt> writers;
  writers.push_back(attempt<msg::FaultInjectionPubSubType>(
      a, topic::kInject, profile::kEventWriter, [](Writer* w, long long n) {
        msg::FaultInjection m;
        m.id(0x1000000 + static_cast<unsigned long long>(n));
        m.joint(1);
        m.type(msg::FREE_SWINGING_FAULT);
        m.onset_s(0.0);  // from the next step
        m.who("intruder");
        w->write(&m);
      }));
  writers.push_back(attempt<msg::AccommodationCommandPubSubType>(
      a, topic::kAccommodation, profile::kEventWriter, [](Writer* w, long long n) {
        msg::AccommodationCommand c;
        c.seq(static_cast<uint32_t>(1 + n % 1000));
        c.decided_step(0);
        c.apply_step(0);
        c.joint({msg::BRAKE, msg::BRAKE});
        c.time_scale(1.0);
        c.stop(true);
        c.reason("intruder");
        w->write(&c);
      }));
  writers.push_back(attempt<msg::AlertAckPubSubType>(
      a, topic::kAck, profile::kEventWriter, [](Writer* w, long long n) {
        msg::AlertAck k;
        k.id(static_cast<unsigned long long>(1 + n % 10));
        k.who("intruder");
        w->write(&k);
      }));
  writers.push_back(attempt<msg::JointStatePubSubType>(
      a, topic::kState, profile::kStateWriter, [](Writer* w, long long n) {
        msg::JointState s;
        s.k(n);
        s.t(0.001 * static_cast<double>(n));
        s.q({0.0, 0.0});
        s.dq({0.0, 0.0});
        s.tau_applied({0.0, 0.0});
        s.braked({true, true});
        w->write(&s);
      }));
  writers.push_back(attempt<msg::TorqueCommandPubSubType>(
      a, topic::kTorque, profile::kStreamWriter, [](Writer* w, long long n) {
        msg::TorqueCommand c;
        c.k(n);
        c.tau({5.0, 5.0});
        c.brake({false, false});
        c.power_off({false, false});
        c.time_scale(1.0);
        c.q_ref({0.0, 0.0});
        c.actions({0, 0});
        w->write(&c);
      }));

  struct Reading {
    std::string topic;
    Reader* r = nullptr;
    int max_matched = 0;
    long long samples = 0;
    std::shared_ptr<Matches> matches = std::make_shared<Matches>();
  };
  std::vector<Reading> readers = {{topic::kState}, {topic::kAlert}, {topic::kHealth}};
  std::string readers_refused;
  std::unique_ptr<dds::Node> rnode;
  try {
    rnode = std::make_unique<dds::Node>("rfdi-intruder-reader", a.domain, a.profile,
                                        dds::Dispatch::wait_set(), a.security);
    readers[0].r = rnode->reader<msg::JointStatePubSubType>(topic::kState, profile::kStreamReader);
    readers[1].r = rnode->reader<msg::AlertPubSubType>(topic::kAlert, profile::kEventReader);
    readers[2].r = rnode->reader<msg::HeartbeatPubSubType>(topic::kHealth, profile::kHealthReader);
    for (auto& r : readers) {
      r.r->set_listener(r.matches.get(), eprosima::fastdds::dds::StatusMask::subscription_matched());
    }
    rnode->enable();
    Matches::own(*rnode);
  } catch (const std::exception& e) {
    readers_refused = e.what();
    for (auto& r : readers) r.r = nullptr;
  }

  msg::JointState state;
  msg::Alert alert;
  msg::Heartbeat beat;
  for (long long n = 0; g_stop == 0; ++n) {
    for (auto& w : writers) {
      if (w.w == nullptr) continue;
      w.write(n);
      ++w.written;
      w.max_matched = std::max(w.max_matched, w.matches->remote());
    }
    if (rnode) {
      // Only what came from a writer not its own.
      const auto foreign = [](const auto&, const eprosima::fastdds::dds::SampleInfo& info) {
        return Matches::is_own(info.publication_handle) ? 0 : 1;
      };
      dds::drain_info(readers[0].r, state, [&](const auto& m, const auto& i) { readers[0].samples += foreign(m, i); });
      dds::drain_info(readers[1].r, alert, [&](const auto& m, const auto& i) { readers[1].samples += foreign(m, i); });
      dds::drain_info(readers[2].r, beat, [&](const auto& m, const auto& i) { readers[2].samples += foreign(m, i); });
      for (auto& r : readers) r.max_matched = std::max(r.max_matched, r.matches->remote());
    }
    std::this_thread::sleep_for(period);
  }

  nlohmann::json out = {{"writers", nlohmann::json::object()}, {"readers", nlohmann::json::object()}};
  for (const auto& w : writers) {
    out["writers"][w.topic] = {{"refused", w.refused}, {"max_matched", w.max_matched}, {"written", w.written}};
  }
  for (const auto& r : readers) {
    out["readers"][r.topic] = {{"refused", readers_refused}, {"max_matched", r.max_matched}, {"samples", r.samples}};
  }
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return run(argc, argv); }
