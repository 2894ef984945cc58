// rfdi_pingpong: the round trip of a bare Fast DDS ping-pong between two processes on this
// machine, with the services' own types (a JointState of two joints), profiles and wait-set
// loop: the floor under the lockstep step period (a lockstep step is one such round trip
// between the plant and the controller, plus whatever the other services cost).
//   rfdi_pingpong [--domain D] [--profile FILE] [--samples N]
// prints the round trip p50 / p99 / max in microseconds. The pong side is this program,
// re-executed with --pong.
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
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

int pong(int domain, const std::string& profile) {
  Node node("rfdi-pong", domain, profile);
  auto* in = node.reader<rfdi::msg::JointStatePubSubType>("bench/ping", rfdi::dds::profile::kStreamReader);
  auto* out = node.writer<rfdi::msg::JointStatePubSubType>("bench/pong", rfdi::dds::profile::kStreamWriter);
  node.enable();
  rfdi::msg::JointState m;
  bool done = false;
  while (!done) {
    node.wait(1s);
    rfdi::dds::drain(in, m, [&](const rfdi::msg::JointState& s) {
      if (s.k() < 0) done = true;
      out->write(const_cast<rfdi::msg::JointState*>(&s));
    });
  }
  std::this_thread::sleep_for(200ms);  // let the last answer go out
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Fast DDS ping-pong round trip between two processes"};
  int domain = 231, samples = 20000;
  std::string profile = std::string(RFDI_SOURCE_DIR) + "/deploy/dds/local.xml";
  bool is_pong = false;
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--profile", profile, "Fast DDS XML profile file");
  app.add_option("--samples", samples, "Round trips to time")->check(CLI::PositiveNumber);
  app.add_flag("--pong", is_pong, "Run the echoing side");
  CLI11_PARSE(app, argc, argv);
  if (is_pong) return pong(domain, profile);

  const pid_t child = fork();
  if (child == 0) {
    execl("/proc/self/exe", argv[0], "--pong", "--domain", std::to_string(domain).c_str(),
          "--profile", profile.c_str(), static_cast<char*>(nullptr));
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
    for (int i = 0; i < samples + 500; ++i) {  // the first 500 warm up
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
  std::printf("pingpong_round_trip_us p50 %.1f p99 %.1f max %.1f samples %zu\n", q(0.5), q(0.99),
              rtt.back(), rtt.size());
  return 0;
}
