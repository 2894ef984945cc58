#include "services/rfdi/webconsole.h"

#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "common/dds/health.h"
#include "common/dds/names.h"
#include "common/dds/node.h"
#include "common/dds/security.h"
#include "common/dds/translate.h"
#include "idl/rfdiPubSubTypes.h"
#include "services/common/service.h"
#include "services/rfdi/webconsole_page.h"
// Last: a header it includes defines a macro that Eigen's headers (above) use as a name.
#include <httplib.h>

namespace rfdi {
namespace {

namespace fdds = eprosima::fastdds::dds;
using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// What the page is told, as server-sent events ("event: NAME\ndata: JSON\n\n"). Every client gets
// the snapshot first (the services, every alert, the latest diagnosis of each joint, the command
// in force), then every event from then on. A client that falls more than the ring behind skips
// to its oldest entry.
class Hub {
 public:
  static std::string frame(const std::string& event, const Json& data) {
    return "event: " + event + "\ndata: " + data.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n\n";
  }
  // A live event; `key` non-empty: it also replaces the snapshot's entry of that key.
  void publish(const std::string& event, const Json& data, const std::string& key = "") {
    const std::string f = frame(event, data);
    {
      std::lock_guard<std::mutex> l(mu_);
      if (!key.empty()) snapshot_[key] = f;
      ring_.emplace_back(next_++, f);
      if (ring_.size() > kRing) ring_.pop_front();
    }
    cv_.notify_all();
  }
  // The snapshot, and the sequence number the client goes on from.
  uint64_t snapshot(std::string& out) {
    std::lock_guard<std::mutex> l(mu_);
    for (const auto& [key, f] : snapshot_) out += f;
    return next_;
  }
  // Appends to `out` every event from `seq` on, waiting at most `timeout` for one; false if none.
  bool next(uint64_t& seq, std::string& out, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> l(mu_);
    cv_.wait_for(l, timeout, [&] { return next_ > seq || stopping_; });
    if (next_ <= seq) return false;
    if (!ring_.empty() && seq < ring_.front().first) seq = ring_.front().first;
    for (const auto& [n, f] : ring_) {
      if (n >= seq) out += f;
    }
    seq = next_;
    return true;
  }
  void stop() {
    {
      std::lock_guard<std::mutex> l(mu_);
      stopping_ = true;
    }
    cv_.notify_all();
  }
  bool stopping() {
    std::lock_guard<std::mutex> l(mu_);
    return stopping_;
  }

 private:
  static constexpr size_t kRing = 4096;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::pair<uint64_t, std::string>> ring_;
  std::map<std::string, std::string> snapshot_;
  uint64_t next_ = 0;
  bool stopping_ = false;
};


template <typename V>
Json array_of(const V& v, int n) {
  Json a = Json::array();
  for (int i = 0; i < n; ++i) a.push_back(v[i]);
  return a;
}

Json alert_json(const dds::AlertEvent& e) {
  const Alert& a = e.alert;
  return {{"id", a.id},
          {"severity", severity_name(a.severity)},
          {"joint", a.joint < 0 ? Json(nullptr) : Json(a.joint + 1)},
          {"t", a.t},
          {"class", fault_class_name(a.cls)},
          {"response", action_name(a.response)},
          {"applied", a.applied},
          {"text", a.text},
          {"source", e.source},
          {"acknowledged", a.acknowledged},
          {"acknowledged_by", e.acknowledged_by}};
}

Json diagnosis_json(const Diagnosis& d) {
  Json candidates = Json::object();
  for (int c = 0; c < kFaultClassCount; ++c) {
    if (d.fit.candidates[c] > 0) {
      candidates[std::string(fault_class_name(static_cast<FaultClass>(c)))] = d.fit.candidates[c];
    }
  }
  return {{"joint", d.joint + 1},          {"class", fault_class_name(d.cls)},
          {"committed", d.committed()},    {"confidence", d.fit.confidence},
          {"t", d.t},                      {"candidates", candidates}};
}

Json accommodation_json(const dds::AccommodationEvent& e, int n) {
  Json joints = Json::array();
  Json probe = Json::array();
  for (int i = 0; i < n; ++i) {
    joints.push_back(joint_action_name(e.cmd.joint[i]));
    probe.push_back(e.cmd.probe_torque[i]);
  }
  return {{"seq", e.seq},         {"apply_step", e.cmd.apply_step}, {"joints", joints},
          {"probe_torque", probe}, {"stop", e.cmd.stop}, {"time_scale", e.cmd.time_scale},
          {"reason", e.reason}};
}

// The DDS side: readers of what the page shows and the acknowledgement's writer, drained by one
// thread into the hub. Every sample is checked by the translators before it is shown; a
// malformed one is counted and left out.
class Watch {
 public:
  Watch(const WebConsoleFlags& f, Hub& hub)
      : f_(f),
        hub_(hub),
        node_("rfdi-console", f.console.domain, f.console.profile, dds::Dispatch::wait_set(),
              dds::Security{f.console.security_dir, f.console.identity}),
        state_r_(node_.watching_reader<msg::JointStatePubSubType>(dds::topic::kState, dds::profile::kStreamReader)),
        residual_r_(node_.watching_reader<msg::ResidualPubSubType>(dds::topic::kResidual, dds::profile::kStreamReader)),
        diagnosis_r_(node_.reader<msg::FaultDiagnosisPubSubType>(dds::topic::kDiagnosis, dds::profile::kEventReader)),
        accommodation_r_(node_.reader<msg::AccommodationCommandPubSubType>(dds::topic::kAccommodation,
                                                                           dds::profile::kEventReader)),
        alert_r_(node_.reader<msg::AlertPubSubType>(dds::topic::kAlert, dds::profile::kEventReader)),
        health_r_(node_.reader<msg::HeartbeatPubSubType>(dds::topic::kHealth, dds::profile::kHealthReader)),
        ack_w_(node_.writer<msg::AlertAckPubSubType>(dds::topic::kAck, dds::profile::kEventWriter)) {
    node_.enable();
  }

  void run(const std::atomic<bool>& stop) {
    auto last_services = Clock::now() - 1s;
    while (!stop.load()) {
      node_.wait(20ms);
      take();
      const auto now = Clock::now();
      if (now - last_services >= 250ms) {
        publish_services(now);
        last_services = now;
      }
    }
  }

  // Sends an acknowledgement as `rfdi ack` does; "" or why not.
  std::string acknowledge(uint64_t id, const std::string& who) {
    msg::AlertAck ack;
    ack.id(id);
    ack.who(who.substr(0, 63));
    std::lock_guard<std::mutex> l(write_mu_);
    if (dds::Node::matched(ack_w_) == 0) return "no supervisor reads acknowledgements";
    if (!ack_w_->write(&ack)) return "the acknowledgement could not be written";
    return "";
  }

 private:
  void take() {
    msg::JointState st;
    dds::drain(state_r_, st, [&](const msg::JointState& m) {
      const int n = static_cast<int>(m.q().size());
      JointSample s;
      if (n < 1 || n > kMaxJoints || !dds::from_msg(m, n, s).empty()) return reject();
      n_ = n;
      if (s.k > 0) dt_ = s.t / static_cast<double>(s.k);
      if (s.k % kEvery != 0) return;
      hub_.publish("state", {{"k", s.k}, {"t", s.t}, {"q", array_of(s.q, n)}, {"dq", array_of(s.dq, n)},
                             {"braked", array_of(s.braked, n)}});
    });
    if (n_ == 0) return;  // the joint count comes with the first state
    msg::Residual res;
    dds::drain(residual_r_, res, [&](const msg::Residual& m) {
      DetectorResult r;
      if (!dds::from_msg(m, n_, r).empty() || static_cast<int>(m.mu().size()) != n_) return reject();
      if (r.k % kEvery != 0 && !std::any_of(r.new_detection.begin(), r.new_detection.end(), [](bool b) { return b; })) {
        return;
      }
      Json mu = Json::array();
      for (int i = 0; i < n_; ++i) mu.push_back(m.mu()[i]);
      hub_.publish("residual", {{"k", r.k}, {"t", static_cast<double>(r.k) * dt_}, {"eps", array_of(r.eps, n_)}, {"dead_zone", array_of(r.dead_zone, n_)},
                                {"mu", mu}, {"detected", array_of(r.detected, n_)}});
    });
    msg::FaultDiagnosis dg;
    dds::drain(diagnosis_r_, dg, [&](const msg::FaultDiagnosis& m) {
      Diagnosis d;
      if (!dds::from_msg(m, n_, d).empty()) return reject();
      hub_.publish("diagnosis", diagnosis_json(d), "diagnosis/" + std::to_string(d.joint));
    });
    msg::AccommodationCommand ac;
    dds::drain(accommodation_r_, ac, [&](const msg::AccommodationCommand& m) {
      dds::AccommodationEvent e;
      if (!dds::from_msg(m, n_, e).empty()) return reject();
      hub_.publish("accommodation", accommodation_json(e, n_), "accommodation");
    });
    msg::Alert al;
    dds::drain(alert_r_, al, [&](const msg::Alert& m) {
      dds::AlertEvent e;
      if (!dds::from_msg(m, n_, e).empty()) return reject();
      char key[32];
      std::snprintf(key, sizeof key, "alert/%020llu", static_cast<unsigned long long>(e.alert.id));
      hub_.publish("alert", alert_json(e), key);
    });
    msg::Heartbeat hb;
    dds::drain(health_r_, hb, [&](const msg::Heartbeat& m) {
      const std::string name = m.name().to_string();
      if (name.empty() || name.size() > 32) return reject();
      seen_[name] = {m, Clock::now()};
    });
  }

  void publish_services(Clock::time_point now) {
    Json list = Json::array();
    for (const auto& [name, s] : seen_) {
      const double age = std::chrono::duration<double>(now - s.at).count();
      const bool done = s.beat.state() == msg::FINISHED || s.beat.state() == msg::SHUTTING_DOWN;
      list.push_back({{"name", name},
                      {"state", dds::service_state_name(s.beat.state())},
                      {"alive", age <= f_.lost_after_s},
                      {"ended", done},
                      {"age_s", age},
                      {"last_step", s.beat.last_step()},
                      {"deadline_misses", s.beat.deadline_misses()},
                      {"rejected", s.beat.rejected()},
                      {"detail", s.beat.detail().to_string()}});
    }
    hub_.publish("services", {{"services", list}, {"malformed", malformed_}}, "services");
  }

  void reject() { ++malformed_; }

  static constexpr int64_t kEvery = 20;  // streams shown at 50 Hz of the run's time
  struct Seen {
    msg::Heartbeat beat;
    Clock::time_point at;
  };
  const WebConsoleFlags& f_;
  Hub& hub_;
  dds::Node node_;
  fdds::DataReader *state_r_, *residual_r_, *diagnosis_r_, *accommodation_r_, *alert_r_, *health_r_;
  fdds::DataWriter* ack_w_;
  std::mutex write_mu_;
  int n_ = 0;
  double dt_ = 0.001;  // the run's step, from the states (t / k)
  uint64_t malformed_ = 0;
  std::map<std::string, Seen> seen_;
};


}  // namespace

CLI::App* add_web_console_command(CLI::App& app, WebConsoleFlags& f) {
  auto* c = app.add_subcommand("console", "Serve the operator's console to a browser (http://127.0.0.1:8080/)");
  c->add_option("--port", f.port, "TCP port (default 8080)")->check(CLI::Range(1, 65535));
  c->add_option("--bind", f.bind, "Address to listen on (default 127.0.0.1: this host only)");
  c->add_option("--domain", f.console.domain, "DDS domain id")->check(CLI::Range(0, 232));
  c->add_option("--profile", f.console.profile, "Fast DDS XML profile file (default: the built-in deploy/dds/local.xml)")
      ->check(CLI::ExistingFile);
  c->add_option("--secure", f.console.security_dir,
                "DDS Security credentials directory (deploy/security/make-credentials.sh makes one)");
  f.console.identity = "console";
  c->add_option("--identity", f.console.identity, "Whose credentials in the --secure directory (default: console)");
  c->add_option("--lost-after", f.lost_after_s, "Seconds of silence after which a service is shown lost")
      ->check(CLI::PositiveNumber);
  return c;
}

int serve_web_console(const WebConsoleFlags& f) {
  if (!f.console.security_dir.empty()) {
    if (const std::string why = dds::check_security({f.console.security_dir, f.console.identity}); !why.empty()) {
      std::fprintf(stderr, "rfdi console: %s\n", why.c_str());
      return 2;
    }
  }
  // SIGINT and SIGTERM are taken by one thread (sigwait), which stops the server: blocked here,
  // before any thread starts, so every thread inherits the mask.
  const sigset_t stop_signals = block_stop_signals();
  signal(SIGPIPE, SIG_IGN);  // a browser that goes away mid-write is an error return, not our end
  Hub hub;
  std::unique_ptr<Watch> watch;
  try {
    watch = std::make_unique<Watch>(f, hub);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rfdi console: %s\n", e.what());
    return 1;
  }
  hub.publish("hello", {{"domain", f.console.domain},
                        {"profile", dds::Node::profile_source(f.console.profile, !f.console.security_dir.empty())}},
              "0hello");

  httplib::Server svr;
  svr.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(kWebConsolePage, "text/html; charset=utf-8");
  });
  svr.Get("/events", [&hub](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-cache");
    auto seq = std::make_shared<uint64_t>(0);
    auto first = std::make_shared<bool>(true);
    res.set_chunked_content_provider("text/event-stream", [&hub, seq, first](size_t, httplib::DataSink& sink) {
      std::string out;
      if (*first) {
        *seq = hub.snapshot(out);
        *first = false;
      } else if (!hub.next(*seq, out, 1000ms)) {
        out = ": quiet\n\n";  // a comment: finds a closed connection
      }
      if (hub.stopping()) return false;
      return sink.write(out.data(), out.size());
    });
  });
  svr.Post("/ack", [&watch](const httplib::Request& req, httplib::Response& res) {
    Json in;
    try {
      in = Json::parse(req.body);
    } catch (const Json::exception&) {
      in = nullptr;
    }
    const auto fail = [&](int status, const std::string& why) {
      res.status = status;
      res.set_content(Json{{"error", why}}.dump(), "application/json");
    };
    if (!in.is_object() || !in.contains("id") || !in["id"].is_number_unsigned() || in["id"].get<uint64_t>() == 0) {
      return fail(400, "expected {\"id\": N (a positive alert id), \"who\": NAME}");
    }
    const std::string who = in.contains("who") && in["who"].is_string() ? in["who"].get<std::string>() : "";
    if (who.empty() || who.size() > 63) return fail(400, "\"who\" must be a name of 1 to 63 bytes");
    if (const std::string why = watch->acknowledge(in["id"].get<uint64_t>(), who); !why.empty()) {
      return fail(503, why);
    }
    res.status = 202;  // sent; the supervisor's confirmation comes as the alert's update
    res.set_content(Json{{"sent", true}}.dump(), "application/json");
  });

  if (!svr.bind_to_port(f.bind.c_str(), f.port)) {
    std::fprintf(stderr, "rfdi console: cannot listen on %s:%d (in use, or not an address of this host)\n",
                 f.bind.c_str(), f.port);
    return 1;
  }
  std::atomic<bool> stop{false};
  std::thread dds_thread([&] { watch->run(stop); });
  std::thread signals([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    stop.store(true);
    hub.stop();  // the event streams end, so the server's workers can
    svr.stop();  // listen_after_bind() returns
  });
  std::printf("rfdi console: http://%s:%d/ (domain %d); Ctrl-C stops it\n", f.bind.c_str(), f.port,
              f.console.domain);
  std::fflush(stdout);
  const bool ok = svr.listen_after_bind();
  const bool asked = stop.load();
  if (!asked) pthread_kill(signals.native_handle(), SIGTERM);  // the server failed: end the waiter
  signals.join();
  stop.store(true);
  hub.stop();
  dds_thread.join();
  if (!ok && !asked) {
    std::fprintf(stderr, "rfdi console: the server stopped\n");
    return 1;
  }
  return 0;
}

}  // namespace rfdi
