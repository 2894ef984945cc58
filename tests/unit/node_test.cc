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
#include <sstream>
#include <thread>

#include "common/dds/names.h"
#include "common/dds/node.h"
#include "idl/rfdiPubSubTypes.h"

namespace rfdi::dds {
namespace {

using namespace std::chrono_literals;

// deploy/dds/local.xml with UDPv4 in place of shared memory.
std::string udp_profile() {
  std::ifstream in("deploy/dds/local.xml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string x = ss.str();
  const auto a = x.find("<type>SHM</type>");
  EXPECT_NE(a, std::string::npos);
  x.replace(a, 16, "<type>UDPv4</type>");
  for (const char* tag : {"segment_size", "port_queue_capacity"}) {
    const auto b = x.find(std::string("<") + tag + ">");
    const auto e = x.find(std::string("</") + tag + ">");
    if (b != std::string::npos) x.erase(b, e + std::string(tag).size() + 3 - b);
  }
  const std::string path = "/tmp/rfdi-node-test-" + std::to_string(getpid()) + ".xml";
  std::ofstream(path) << x;
  return path;
}

int test_domain() { return 200 + static_cast<int>(getpid() % 30); }

TEST(NodeReceiveThread, EverySampleReachesTheWorkOneThreadAtATime) {
  const std::string profile = udp_profile();
  Node sub("rfdi-node-test-sub", test_domain(), profile, Dispatch::receive_thread());
  auto* r = sub.reader<msg::JointStatePubSubType>("test/node", profile::kStreamReader);
  Node pub("rfdi-node-test-pub", test_domain(), profile);
  auto* w = pub.writer<msg::JointStatePubSubType>("test/node", profile::kStreamWriter);
  sub.enable();
  pub.enable();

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
      drain(r, buf, [&](const msg::JointState& m) {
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
  const auto give_up = std::chrono::steady_clock::now() + 20s;
  while ((Node::matched(w) < 1 || calls.load() == 0) && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_EQ(Node::matched(w), 1);
  ASSERT_GT(calls.load(), 0);
  msg::JointState m;
  m.q({0.0, 0.0});
  m.dq({0.0, 0.0});
  m.tau_applied({0.0, 0.0});
  for (int k = 0; k < kSamples; ++k) {
    m.k(k);
    w->write(&m);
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
    w->write(&m);
  }
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(received.load(), kSamples);
  EXPECT_TRUE(in_order);
  EXPECT_EQ(overlaps.load(), 0);
  EXPECT_FALSE(called_after.load());
  EXPECT_GT(calls.load(), 0);
  std::remove(profile.c_str());
}

TEST(NodeReceiveThread, AnExceptionInTheWorkComesOutOfRun) {
  const std::string profile = udp_profile();
  Node sub("rfdi-node-test-sub2", test_domain(), profile, Dispatch::receive_thread());
  auto* r = sub.reader<msg::JointStatePubSubType>("test/node2", profile::kStreamReader);
  Node pub("rfdi-node-test-pub2", test_domain(), profile);
  auto* w = pub.writer<msg::JointStatePubSubType>("test/node2", profile::kStreamWriter);
  sub.enable();
  pub.enable();
  std::thread writer([&] {
    const auto give_up = std::chrono::steady_clock::now() + 20s;
    while (Node::matched(w) < 1 && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(10ms);
    msg::JointState m;
    m.k(7);
    w->write(&m);
  });
  msg::JointState buf;
  bool caught = false;
  try {
    sub.run([&] {
      drain(r, buf, [&](const msg::JointState& m) {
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
  std::remove(profile.c_str());
}

}  // namespace
}  // namespace rfdi::dds
