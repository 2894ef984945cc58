// rfdi_rogue: a misbehaving publisher for the system tests. Joins a domain and writes malformed
// samples on rfdi/plant/state until SIGTERM: alternately the wrong joint count and a NaN.
//   rfdi_rogue DOMAIN PROFILE RATE_HZ
#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "common/dds/names.h"
#include "common/dds/node.h"
#include "idl/rfdiPubSubTypes.h"

namespace {
volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: rfdi_rogue DOMAIN PROFILE RATE_HZ\n");
    return 2;
  }
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  rfdi::dds::Node node("rfdi-rogue", std::atoi(argv[1]), argv[2]);
  auto* w = node.writer<rfdi::msg::JointStatePubSubType>(rfdi::dds::topic::kState,
                                                          rfdi::dds::profile::kStateWriter);
  node.enable();
  const auto period = std::chrono::duration<double>(1.0 / std::atof(argv[3]));
  rfdi::msg::JointState m;
  long long n = 0;
  while (g_stop == 0) {
    m.k(n % 50000);
    m.t(0.001 * static_cast<double>(n % 50000));
    if (n % 2 == 0) {
      m.q({0.1, 0.2, 0.3});  // three joints on a two-joint arm
      m.dq({0.0, 0.0, 0.0});
      m.tau_applied({0.0, 0.0, 0.0});
    } else {
      m.q({NAN, 0.2});
      m.dq({0.0, 0.0});
      m.tau_applied({0.0, 0.0});
    }
    w->write(&m);
    ++n;
    std::this_thread::sleep_for(period);
  }
  std::printf("%lld malformed samples written\n", n);
  return 0;
}
