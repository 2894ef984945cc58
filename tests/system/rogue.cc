// rfdi_rogue: a misbehaving publisher for the system tests. Joins a domain and writes samples
// nobody in rfdi wrote, until SIGTERM:
//   malformed: on rfdi/plant/state, alternately the wrong joint count and a NaN;
//   crafted:   well-formed samples that a service must not obey, one of each in turn: a
//              FaultDiagnosis with index 0xFFFFFFFF, an Alert announcing response 2^31 - 1, a
//              JointState at step 10^12 and one 100 steps ahead of the plant's (from its
//              heartbeat), an AccommodationCommand with seq 0xFFFFFFFF that brakes every joint, a
//              SupervisorStatus at step 9*10^18, and heartbeats naming the plant and the
//              supervisor from a pid that does not exist.
//   rfdi_rogue DOMAIN PROFILE RATE_HZ [malformed|crafted]
#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <unistd.h>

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

int malformed(dds::Node& node, std::chrono::duration<double> period) {
  auto* w = node.writer<msg::JointStatePubSubType>(topic::kState, profile::kStateWriter);
  node.enable();
  msg::JointState m;
  long long n = 0;
  while (g_stop == 0) {
    m.k(n % 50000);
    m.t(0.001 * static_cast<double>(n % 50000));
    if (n % 2 == 0) {
      m.q({0.1, 0.2, 0.3});  // three joints on a two-joint arm
      m.dq({0.0, 0.0, 0.0});
      m.tau_applied({0.0, 0.0, 0.0});
      m.braked({false, false, false});
    } else {
      m.q({NAN, 0.2});
      m.dq({0.0, 0.0});
      m.tau_applied({0.0, 0.0});
      m.braked({false, false});
    }
    w->write(&m);
    ++n;
    std::this_thread::sleep_for(period);
  }
  std::printf("%lld malformed samples written\n", n);
  return 0;
}

int crafted(dds::Node& node, std::chrono::duration<double> period) {
  auto* diag_w = node.writer<msg::FaultDiagnosisPubSubType>(topic::kDiagnosis, profile::kEventWriter);
  auto* alert_w = node.writer<msg::AlertPubSubType>(topic::kAlert, profile::kEventWriter);
  auto* state_w = node.writer<msg::JointStatePubSubType>(topic::kState, profile::kStateWriter);
  auto* cmd_w = node.writer<msg::AccommodationCommandPubSubType>(topic::kAccommodation, profile::kEventWriter);
  auto* status_w = node.writer<msg::SupervisorStatusPubSubType>(topic::kStatus, profile::kStreamWriter);
  auto* health_w = node.writer<msg::HeartbeatPubSubType>(topic::kHealth, profile::kHealthWriter);
  auto* health_r = node.reader<msg::HeartbeatPubSubType>(topic::kHealth, profile::kHealthReader);
  node.enable();
  long long plant_step = 0;
  msg::Heartbeat hb;
  long long n = 0;
  while (g_stop == 0) {
    dds::drain(health_r, hb, [&](const msg::Heartbeat& h) {
      if (h.name().to_string() == dds::service::kPlant && h.pid() != 999999) plant_step = h.last_step();
    });
    switch (n % 8) {
      case 0: {
        msg::FaultDiagnosis d;
        d.index(0xFFFFFFFFu);
        d.joint(1);
        d.cls(msg::FREE_SWINGING);
        d.k(1);
        d.candidates(std::vector<double>(7, 0.0));
        diag_w->write(&d);
        break;
      }
      case 1: {
        msg::Alert a;
        a.id(5);
        a.severity(msg::CRITICAL);
        a.text("forged");
        a.source("supervisor");
        a.response(msg::SAFE_STOP);
        a.response_index(2147483647);
        alert_w->write(&a);
        break;
      }
      case 2:
      case 3: {
        msg::JointState s;
        s.k(n % 8 == 2 ? 1000000000000LL : plant_step + 100);
        s.t(0.001 * static_cast<double>(s.k()));
        s.q({0.0, 0.0});
        s.dq({0.0, 0.0});
        s.tau_applied({0.0, 0.0});
        s.braked({false, false});
        state_w->write(&s);
        break;
      }
      case 4: {
        msg::AccommodationCommand c;
        c.seq(0xFFFFFFFFu);
        c.decided_step(1);
        c.apply_step(1);
        c.joint({msg::BRAKE, msg::BRAKE});
        c.time_scale(1.0);
        c.stop(true);
        c.reason("forged");
        cmd_w->write(&c);
        break;
      }
      case 5: {
        msg::SupervisorStatus st;
        st.k(9000000000000000000LL);
        st.commands(1000);
        status_w->write(&st);
        break;
      }
      case 6:
      case 7: {
        msg::Heartbeat h;
        h.name(n % 8 == 6 ? dds::service::kPlant : dds::service::kSupervisor);
        h.pid(999999);  // no such process
        char host[64] = {};
        gethostname(host, sizeof host - 1);
        h.host(host);
        h.state(msg::RUNNING);
        h.last_step(1);
        health_w->write(&h);
        break;
      }
    }
    ++n;
    std::this_thread::sleep_for(period);
  }
  std::printf("%lld crafted samples written\n", n);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4 && argc != 5) {
    std::fprintf(stderr, "usage: rfdi_rogue DOMAIN PROFILE RATE_HZ [malformed|crafted]\n");
    return 2;
  }
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  const std::string mode = argc == 5 ? argv[4] : "malformed";
  rfdi::dds::Node node("rfdi-rogue", std::atoi(argv[1]), argv[2]);
  const auto period = std::chrono::duration<double>(1.0 / std::atof(argv[3]));
  if (mode == "malformed") return malformed(node, period);
  if (mode == "crafted") return crafted(node, period);
  std::fprintf(stderr, "rfdi_rogue: unknown mode '%s'\n", mode.c_str());
  return 2;
}
