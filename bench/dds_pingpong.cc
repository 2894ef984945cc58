// rfdi_pingpong: the round trip of a bare Fast DDS ping-pong between two processes on this
// machine, with the services' own types (a JointState of two joints), profiles and wait-set
// loop: the floor under the lockstep step period (a lockstep step is one such round trip
// between the plant and the controller, plus whatever the other services cost).
//   rfdi_pingpong [--domain D] [--profile FILE] [--samples N] [--listener]
// prints the round trip p50 / p99 / max in microseconds. --listener answers in Fast DDS's receive
// thread on both sides (as the services do), instead of waking a thread through a wait set. The pong side is this program,
// re-executed with --pong.
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <mutex>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include "common/dds/names.h"
#include "common/dds/node.h"
#include "idl/rfdiPubSubTypes.h"

#ifndef RFDI_SOURCE_DIR
#define RFDI_SOURCE_DIR "."
#endif

namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using rfdi::dds::Node;

// Answers in Fast DDS's receive thread (the listener), without handing over to another thread.
class Echo : public eprosima::fastdds::dds::DataReaderListener {
 public:
  explicit Echo(eprosima::fastdds::dds::DataWriter* out) : out_(out) {}
  void on_data_available(eprosima::fastdds::dds::DataReader* r) override {
    rfdi::dds::drain(r, m_, [&](const rfdi::msg::JointState& s) {
      if (s.k() < 0) done = true;
      out_->write(const_cast<rfdi::msg::JointState*>(&s));
    });
  }
  std::atomic<bool> done{false};

 private:
  eprosima::fastdds::dds::DataWriter* out_;
  rfdi::msg::JointState m_;
};

int pong(int domain, const std::string& profile, bool listener) {
  Node node("rfdi-pong", domain, profile);
  auto* in = node.reader<rfdi::msg::JointStatePubSubType>("bench/ping", rfdi::dds::profile::kStreamReader);
  auto* out = node.writer<rfdi::msg::JointStatePubSubType>("bench/pong", rfdi::dds::profile::kStreamWriter);
  Echo echo(out);
  if (listener) in->set_listener(&echo, eprosima::fastdds::dds::StatusMask::data_available());
  node.enable();
  rfdi::msg::JointState m;
  bool done = false;
  while (listener && !echo.done) std::this_thread::sleep_for(10ms);
  while (!done && !listener) {
    node.wait(1s);
    rfdi::dds::drain(in, m, [&](const rfdi::msg::JointState& s) {
      if (s.k() < 0) done = true;
      out->write(const_cast<rfdi::msg::JointState*>(&s));
    });
  }
  std::this_thread::sleep_for(200ms);  // let the last answer go out
  in->set_listener(nullptr);
  return 0;
}

// The pinging side in listener mode: each answer, taken in the receive thread, sends the next ping.
class Pinger : public eprosima::fastdds::dds::DataReaderListener {
 public:
  Pinger(eprosima::fastdds::dds::DataWriter* out, int total, std::vector<double>& rtt)
      : out_(out), total_(total), rtt_(rtt) {
    m_.q({0.1, 0.2});
    m_.dq({0.0, 0.0});
    m_.tau_applied({0.0, 0.0});
  }
  void start() {
    std::lock_guard<std::mutex> l(mu_);
    send(0);
  }
  void on_data_available(eprosima::fastdds::dds::DataReader* r) override {
    std::lock_guard<std::mutex> l(mu_);
    if (closed_) return;
    rfdi::dds::drain(r, back_, [&](const rfdi::msg::JointState& s) {
      if (s.k() != cur_) return;
      if (cur_ >= 500) rtt_.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0_).count());
      if (cur_ + 1 < total_) {
        send(cur_ + 1);
      } else {
        done = true;
      }
    });
  }
  // After this no callback touches the results (one may still be running when the listener is
  // removed).
  void close() {
    std::lock_guard<std::mutex> l(mu_);
    closed_ = true;
  }
  [[nodiscard]] int64_t sent() {
    std::lock_guard<std::mutex> l(mu_);
    return cur_;
  }
  std::atomic<bool> done{false};

 private:
  void send(int k) {
    cur_ = k;
    m_.k(k);
    t0_ = Clock::now();
    out_->write(&m_);
  }
  eprosima::fastdds::dds::DataWriter* out_;
  int total_;
  std::vector<double>& rtt_;
  std::mutex mu_;
  rfdi::msg::JointState m_, back_;
  int64_t cur_ = -1;
  bool closed_ = false;
  Clock::time_point t0_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Fast DDS ping-pong round trip between two processes"};
  int domain = 231, samples = 20000;
  std::string profile = std::string(RFDI_SOURCE_DIR) + "/deploy/dds/local.xml";
  bool is_pong = false, listener = false;
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--profile", profile, "Fast DDS XML profile file");
  app.add_option("--samples", samples, "Round trips to time")->check(CLI::PositiveNumber);
  app.add_flag("--pong", is_pong, "Run the echoing side");
  app.add_flag("--listener", listener,
               "Both sides answer in Fast DDS's receive thread (a DataReaderListener) instead of "
               "waking their own thread through a wait set");
  CLI11_PARSE(app, argc, argv);
  if (is_pong) return pong(domain, profile, listener);

  const pid_t child = fork();
  if (child == 0) {
    execl("/proc/self/exe", argv[0], "--pong", "--domain", std::to_string(domain).c_str(),
          "--profile", profile.c_str(), listener ? "--listener" : "--pong",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  std::vector<double> rtt;
  {
    Node node("rfdi-ping", domain, profile);
    auto* out = node.writer<rfdi::msg::JointStatePubSubType>("bench/ping", rfdi::dds::profile::kStreamWriter);
    auto* in = node.reader<rfdi::msg::JointStatePubSubType>("bench/pong", rfdi::dds::profile::kStreamReader);
    node.enable();
    const auto give_up = Clock::now() + 20s;
    while ((Node::matched(out) < 1 || Node::matched(in) < 1) && Clock::now() < give_up) {
      std::this_thread::sleep_for(10ms);
    }
    std::this_thread::sleep_for(200ms);
    rfdi::msg::JointState m, back;
    m.q({0.1, 0.2});
    m.dq({0.0, 0.0});
    m.tau_applied({0.0, 0.0});
    rtt.reserve(static_cast<size_t>(samples));
    Pinger pinger(out, samples + 500, rtt);
    if (listener) {
      in->set_listener(&pinger, eprosima::fastdds::dds::StatusMask::data_available());
      pinger.start();
      int64_t last = -1;
      while (!pinger.done) {
        std::this_thread::sleep_for(1s);
        const int64_t now = pinger.sent();
        if (now == last && !pinger.done) {
          std::fprintf(stderr, "rfdi_pingpong: no answer to %ld within 1 s\n", static_cast<long>(now));
          break;
        }
        last = now;
      }
      in->set_listener(nullptr);
      pinger.close();
    }
    for (int i = 0; i < (listener ? 0 : samples + 500); ++i) {  // the first 500 warm up
      m.k(i);
      const auto t0 = Clock::now();
      out->write(&m);
      bool got = false;
      while (!got && Clock::now() - t0 < 1s) {
        node.wait(100ms);
        rfdi::dds::drain(in, back, [&](const rfdi::msg::JointState& s) { got |= s.k() == i; });
      }
      if (!got) {
        std::fprintf(stderr, "rfdi_pingpong: no answer to %d within 1 s\n", i);
        break;
      }
      if (i >= 500) rtt.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    }
    m.k(-1);
    out->write(&m);
    std::this_thread::sleep_for(100ms);
  }
  int st = 0;
  waitpid(child, &st, 0);
  if (rtt.empty()) return 1;
  std::sort(rtt.begin(), rtt.end());
  const auto q = [&](double p) { return rtt[static_cast<size_t>(p * (rtt.size() - 1))]; };
  std::printf("%s ", listener ? "listener" : "waitset");
  std::printf("pingpong_round_trip_us p50 %.1f p99 %.1f max %.1f samples %zu\n", q(0.5), q(0.99),
              rtt.back(), rtt.size());
  return 0;
}
