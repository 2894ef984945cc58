// Node::run with Dispatch::kReceiveThread over a real Fast DDS participant pair in one process
// (UDP over loopback, so no shared-memory files are left; within one process Fast DDS delivers
// in the writer's thread, which then runs the work as a receive thread would): every sample
// reaches the work function, which never runs on two threads at once nor after run() returns,
// and an exception thrown there comes out of run().
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>

#include "common/dds/names.h"
#include "common/dds/node.h"
#include "idl/rfdiPubSubTypes.h"

namespace rfdi::dds {
namespace {

using namespace std::chrono_literals;

// deploy/dds/local.xml with its UDPv4 transport only, no shared memory.
std::string udp_profile() {
  std::ifstream in("deploy/dds/local.xml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string x = ss.str();
  const std::string shm = "<transport_id>rfdi_shm</transport_id><transport_id>rfdi_udp</transport_id>";
  const auto a = x.find(shm);
  EXPECT_NE(a, std::string::npos);
  if (a != std::string::npos) x.replace(a, shm.size(), "<transport_id>rfdi_udp</transport_id>");
  const std::string path = "/tmp/rfdi-node-test-" + std::to_string(getpid()) + ".xml";
  std::ofstream(path) << x;
  return path;
}

int test_domain() { return 200 + static_cast<int>(getpid() % 30); }

// A node whose work runs in the receive thread, reading `topic`, and a plain node writing it.
struct Pair {
  explicit Pair(const std::string& topic)
      : profile(udp_profile()),
        sub("rfdi-node-test-sub", test_domain(), profile, Dispatch::receive_thread()),
        r(sub.reader<msg::JointStatePubSubType>(topic, profile::kStreamReader)),
        pub("rfdi-node-test-pub", test_domain(), profile),
        w(pub.writer<msg::JointStatePubSubType>(topic, profile::kStreamWriter)) {
    sub.enable();
    pub.enable();
  }
  ~Pair() { std::remove(profile.c_str()); }
  // Waits up to 20 s for the reader to match, and for `ready` if given.
  bool matched(const std::function<bool()>& ready = [] { return true; }) const {
    const auto give_up = std::chrono::steady_clock::now() + 20s;
    while ((Node::matched(w) < 1 || !ready()) && std::chrono::steady_clock::now() < give_up) {
      std::this_thread::sleep_for(10ms);
    }
    return Node::matched(w) == 1 && ready();
  }

  std::string profile;
  Node sub;
  fdds::DataReader* r;
  Node pub;
  fdds::DataWriter* w;
};

TEST(NodeReceiveThread, EverySampleReachesTheWorkOneThreadAtATime) {
  Pair p("test/node");
  Node& sub = p.sub;

  constexpr int kSamples = 2000;
  std::atomic<int> inside{0}, overlaps{0}, calls{0};
  std::atomic<bool> returned{false}, called_after{false};
  std::atomic<int64_t> received{0};
  int64_t last = -1;
  bool in_order = true;
  msg::JointState buf;
  std::thread runner([&] {
    sub.run([&] {
      if (returned) called_after = true;
      if (inside.fetch_add(1) != 0) ++overlaps;
      ++calls;
      drain(p.r, buf, [&](const msg::JointState& m) {
        in_order &= m.k() == last + 1;
        last = m.k();
        ++received;
      });
      if (received == kSamples) sub.stop();
      inside.fetch_sub(1);
      // Longer than the test waits: only the samples' own wake-ups can get them all processed,
      // so a lost one fails the test instead of being picked up by a timeout.
      return std::chrono::nanoseconds(60s);
    });
    returned = true;
  });
  struct Join {  // also when an assertion below returns early
    Node& n;
    std::thread& t;
    ~Join() {
      n.stop();
      if (t.joinable()) t.join();
    }
  } join{sub, runner};
  // The first call of the work comes after run() has set the listeners: from then on only the
  // samples' own wake-ups drive it.
  ASSERT_TRUE(p.matched([&] { return calls.load() > 0; }));
  const auto give_up = std::chrono::steady_clock::now() + 20s;
  msg::JointState m;
  m.q({0.0, 0.0});
  m.dq({0.0, 0.0});
  m.tau_applied({0.0, 0.0});
  for (int k = 0; k < kSamples; ++k) {
    m.k(k);
    p.w->write(&m);
    if (k % 50 == 0) std::this_thread::sleep_for(1ms);  // both kinds of wake-up: bursts, single
    // Never more than half the reader's history (1000) outstanding: a work function held up by
    // a loaded machine must not lose samples to KEEP_LAST, which is not what is tested here.
    while (k - received.load() > 500 && std::chrono::steady_clock::now() < give_up + 20s) {
      std::this_thread::sleep_for(100us);
    }
  }
  const auto until = std::chrono::steady_clock::now() + 20s;
  while (!returned && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(10ms);
  if (!returned) sub.stop();
  if (runner.joinable()) runner.join();
  for (int i = 0; i < 20; ++i) {  // late samples after run() returned must not call the work
    m.k(kSamples + i);
    p.w->write(&m);
  }
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(received.load(), kSamples);
  EXPECT_TRUE(in_order);
  EXPECT_EQ(overlaps.load(), 0);
  EXPECT_FALSE(called_after.load());
  EXPECT_GT(calls.load(), 0);
}

TEST(NodeReceiveThread, AnExceptionInTheWorkComesOutOfRun) {
  Pair p("test/node2");
  Node& sub = p.sub;
  std::thread writer([&] {
    p.matched();
    msg::JointState m;
    m.k(7);
    p.w->write(&m);
  });
  msg::JointState buf;
  bool caught = false;
  try {
    sub.run([&] {
      drain(p.r, buf, [&](const msg::JointState& m) {
        if (m.k() == 7) throw std::runtime_error("bad sample 7");
      });
      return std::chrono::nanoseconds(100ms);
    });
  } catch (const std::runtime_error& e) {
    caught = std::string(e.what()) == "bad sample 7";
  }
  writer.join();
  EXPECT_TRUE(caught);
  EXPECT_TRUE(sub.stopped());
}

}  // namespace
}  // namespace rfdi::dds
