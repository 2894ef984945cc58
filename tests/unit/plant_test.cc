// Faults injected into a running plant (rfdi/plant/inject) against the same faults configured.
#include <gtest/gtest.h>

#include <cmath>

#include "common/config/config.h"
#include "common/sim/simulation.h"

namespace rfdi {
namespace {

SystemParams params(const std::vector<std::string>& faults) {
  ConfigBuilder b;
  for (const auto& f : faults) b.add_fault(f);
  return b.build();
}

// Runs `steps` steps with a torque that excites both joints; `before_step(k, plant)` runs first.
template <typename F>
std::vector<PlantTruth> run(const SystemParams& p, int steps, F before_step) {
  Plant plant(make_plant_robot(p), p.plant);
  std::vector<PlantTruth> out;
  TorqueCommand cmd;
  cmd.tau = Vec::Zero(plant.dof());
  for (int k = 0; k < steps; ++k) {
    before_step(k, plant);
    cmd.k = k;
    for (int i = 0; i < plant.dof(); ++i) cmd.tau[i] = 2.0 * std::sin(0.003 * k + i);
    plant.step(cmd);
    out.push_back(plant.truth());
  }
  return out;
}

void expect_same(const std::vector<PlantTruth>& a, const std::vector<PlantTruth>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].q, b[k].q) << "step " << k;
    ASSERT_EQ(a[k].dq, b[k].dq) << "step " << k;
    ASSERT_EQ(a[k].zeta, b[k].zeta) << "step " << k;
    ASSERT_EQ(a[k].fault_active, b[k].fault_active) << "step " << k;
  }
}

TEST(PlantInject, AFutureOnsetIsExactlyTheConfiguredFault) {
  for (const std::string spec : {"joint=2,type=free_swinging,onset=0.5", "joint=1,type=ramp,onset=0.5,slope=0.3",
                                 "joint=1,type=saturated,onset=0.5,tau_max=0.4", "joint=2,type=locked,onset=0.5"}) {
    const auto configured = run(params({spec}), 1500, [](int, Plant&) {});
    const SystemParams p = params({spec});
    SystemParams healthy = params({});
    const FaultSpec f = p.plant.faults.at(0);
    const auto injected = run(healthy, 1500, [&](int k, Plant& plant) {
      if (k == 200) {
        const FaultSpec& kept = plant.inject(f);
        EXPECT_EQ(kept.onset_s, f.onset_s);
      }
    });
    SCOPED_TRACE(spec);
    expect_same(configured, injected);
    EXPECT_FALSE(injected[498].fault_active[f.joint]);
    EXPECT_TRUE(injected[500].fault_active[f.joint]);
  }
}

TEST(PlantInject, APassedOnsetAppliesFromTheNextStep) {
  const SystemParams healthy = params({});
  FaultSpec f;
  f.joint = 1;
  f.type = FaultType::kFreeSwinging;
  f.onset_s = 0.1;  // long past at step 700
  const auto injected = run(healthy, 1000, [&](int k, Plant& plant) {
    if (k == 700) {
      EXPECT_DOUBLE_EQ(plant.inject(f).onset_s, 0.7);
    }
  });
  const auto configured = run(params({"joint=2,type=free_swinging,onset=0.7"}), 1000, [](int, Plant&) {});
  EXPECT_FALSE(injected[698].fault_active[1]);
  EXPECT_TRUE(injected[700].fault_active[1]);
  // Free-swinging: the fault torque is the whole command from then on (zeta = tau - 0).
  EXPECT_NEAR(injected[800].zeta[1], 2.0 * std::sin(0.003 * 800 + 1), 1e-12);
  for (size_t k = 0; k < injected.size(); ++k) {
    ASSERT_NEAR(injected[k].q[1], configured[k].q[1], 1e-12) << "step " << k;
  }
}

TEST(PlantInject, RejectsWhatCannotBeApplied) {
  Plant plant(make_plant_robot(params({})), params({}).plant);
  FaultSpec f;
  f.joint = 2;  // a third joint on a two-link arm
  EXPECT_THROW(plant.inject(f), std::invalid_argument);
  f.joint = 0;
  f.type = FaultType::kRamp;
  f.slope = std::nan("");
  EXPECT_THROW(plant.inject(f), std::invalid_argument);
  f.type = FaultType::kSaturated;
  f.slope = 0;
  f.tau_max = -1;
  EXPECT_THROW(plant.inject(f), std::invalid_argument);
  f.tau_max = 0.5;
  for (size_t i = 0; i < Plant::kMaxFaults; ++i) plant.inject(f);
  EXPECT_THROW(plant.inject(f), std::invalid_argument);
}

}  // namespace
}  // namespace rfdi
