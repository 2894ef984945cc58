// The evaluator's scoring of a fault injected while running, against the same fault configured.
#include <gtest/gtest.h>

#include "common/config/config.h"
#include "common/sim/evaluator.h"

namespace rfdi {
namespace {

// Feeds steps 0..steps-1 of a run in which joint 1 is detected at 1.1 s, with a zero signature
// active from then on.
void feed(Evaluator& e, const SystemParams& p, int steps) {
  const int n = 2;
  JointSample s;
  s.q = s.dq = s.tau_applied = Vec::Zero(n);
  PlantTruth t;
  t.q = t.dq = t.ddq = t.zeta = t.zeta_bar = t.brake_torque = Vec::Zero(n);
  Reference ref{Vec::Zero(n), Vec::Zero(n), Vec::Zero(n)};
  DetectorResult det;
  det.eps = det.dead_zone = Vec::Zero(n);
  Signature sig;
  sig.zeta_hat = sig.zeta_tau = sig.e = Vec::Zero(n);
  for (int k = 0; k < steps; ++k) {
    s.k = t.k = det.k = sig.k = k;
    s.t = t.t = k * p.dt;
    det.new_detection[0] = k == 1100;
    sig.active = k >= 1100;
    t.zeta[0] = k >= 1000 ? 1.0 : 0.0;
    e.add(s, t, ref, det, sig, {}, AccommodationCommand{});
  }
}

TEST(Evaluator, AnInjectedFaultEndsTheOpenIdentificationWindowLikeAConfiguredOne) {
  ConfigBuilder configured_b;
  configured_b.add_fault("joint=1,type=free_swinging,onset=1");
  configured_b.add_fault("joint=2,type=free_swinging,onset=5");
  configured_b.set("run.duration_s=8");
  const SystemParams configured = configured_b.build();
  ConfigBuilder injected_b;
  injected_b.add_fault("joint=1,type=free_swinging,onset=1");
  injected_b.set("run.duration_s=8");
  const SystemParams injected = injected_b.build();

  Evaluator a(configured), b(injected);
  feed(a, configured, 3000);
  feed(b, injected, 3000);
  b.add_fault(configured.plant.faults[1]);  // injected at 3 s, onset 5 s
  ASSERT_EQ(a.identification().size(), 1u);
  ASSERT_EQ(b.identification().size(), 1u);
  EXPECT_DOUBLE_EQ(a.identification()[0].to, 5.0);
  EXPECT_DOUBLE_EQ(b.identification()[0].to, 5.0);
  EXPECT_DOUBLE_EQ(b.identification()[0].from, 2.1);
  ASSERT_EQ(b.faults().size(), 2u);
  EXPECT_EQ(b.faults()[1].joint, 1);
  EXPECT_EQ(a.detections().size(), 1u);
  EXPECT_FALSE(a.detections()[0].false_alarm);
  EXPECT_NEAR(a.detections()[0].delay_ms, 100.0, 1e-9);
}

}  // namespace
}  // namespace rfdi
