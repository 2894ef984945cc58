// The plant's integrator against a fine-step reference: the scenarios' own command sequences
// (recorded from a closed-loop run, faults, brakes and power cuts included) replayed open loop
// into the plant as configured and into the same plant integrated by RK4 at 1/100 of the control
// step (dt / 100 = 10 us), whose own error is ~(10 us / 250 us)^4 = 3e-6 of RK4 at 4 sub-steps'.
// The bounds, over every step of each scenario, with the errors measured on 2 vCPU EPYC in the
// comments:
//   - as configured (DP5, sub-steps of dt / 2^m down to dt / 8 chosen by its error estimate at
//     1e-12 rad): without brakes (the seed's scenarios, a lock) position 2e-10 rad (measured
//     2.5e-11, a millionth of one encoder count 2 pi / (4096 * 42) = 3.7e-5 rad), velocity 5e-9
//     rad/s (3.4e-10), the step-averaged fault torque 5e-7 N*m (5.6e-8, at the lock's impulse);
//     with brakes (accommodation) a brake holds its joint at the end of the first sub-step that
//     finds it slower than hold_speed, so the hold comes up to one sub-step apart from the
//     reference's: position 5e-7 rad (1.2e-7), velocity 1e-7 rad/s (1.6e-8), the step-averaged
//     brake torque of that step 0.02 N*m (0.0038).
//   - RK4 at 4 sub-steps (plant.integrator RK4, the integrator before DP5): position 5e-9 rad
//     (6.6e-10), velocity 1e-6 rad/s (1.5e-7), fault torque 1e-5 N*m (2e-7); with brakes 1e-6 rad
//     (3.3e-7), 3e-6 rad/s (7.5e-7), 0.05 N*m (0.0165).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "common/config/config.h"
#include "common/sim/simulation.h"

namespace rfdi {
namespace {

constexpr int kReferenceSubsteps = 100;

struct Bound {
  const char* scenario;
  double q, dq, torque;  // rad, rad/s, N*m
};
constexpr Bound kDp5Bounds[] = {
    {"fault_free", 2e-10, 5e-9, 5e-7},    {"paper_free_swinging", 2e-10, 5e-9, 5e-7},
    {"paper_ramp", 2e-10, 5e-9, 5e-7},    {"paper_saturated", 2e-10, 5e-9, 5e-7},
    {"locked_joint", 2e-10, 5e-9, 5e-7},  {"accommodation", 5e-7, 1e-7, 0.02},
};
constexpr Bound kRk4Bounds[] = {
    {"fault_free", 5e-9, 1e-6, 1e-5},    {"paper_free_swinging", 5e-9, 1e-6, 1e-5},
    {"paper_ramp", 5e-9, 1e-6, 1e-5},    {"paper_saturated", 5e-9, 1e-6, 1e-5},
    {"locked_joint", 5e-9, 1e-6, 1e-5},  {"accommodation", 1e-6, 3e-6, 0.05},
};

// RFDI_PLANT_SET="plant.substeps=2 plant.tolerance=1e-11": overrides on every scenario, to
// measure another configuration of the integrator against the same reference (the bounds are
// still the configured one's).
SystemParams scenario(const std::string& name) {
  ConfigBuilder b;
  b.add_file("deploy/scenarios/" + name + ".pbtxt");
  if (const char* sets = std::getenv("RFDI_PLANT_SET")) {
    std::istringstream in(sets);
    for (std::string s; in >> s;) b.set(s);
  }
  return b.build();
}

std::vector<TorqueCommand> commands_of(const SystemParams& p) {
  std::vector<TorqueCommand> out;
  out.reserve(p.steps);
  Simulation sim(p);
  sim.run([&](const StepView& v) { out.push_back(v.command); });
  return out;
}

struct Errors {
  double q = 0, dq = 0, torque = 0;
  IntegratorStats stats;  // of the plant as configured
};

Errors replay(const SystemParams& p, const std::vector<TorqueCommand>& cmds) {
  Plant plant(make_plant_robot(p), p.plant);
  PlantParams fine_params = p.plant;
  fine_params.integrator = PlantIntegrator::kRk4;
  fine_params.substeps = kReferenceSubsteps;
  Plant fine(make_plant_robot(p), fine_params);
  Errors e;
  for (const TorqueCommand& c : cmds) {
    plant.step(c);
    fine.step(c);
    const PlantTruth& a = plant.truth();
    const PlantTruth& b = fine.truth();
    e.q = std::max(e.q, (a.q - b.q).cwiseAbs().maxCoeff());
    e.dq = std::max(e.dq, (a.dq - b.dq).cwiseAbs().maxCoeff());
    e.torque = std::max({e.torque, (a.zeta - b.zeta).cwiseAbs().maxCoeff(),
                         (a.brake_torque - b.brake_torque).cwiseAbs().maxCoeff()});
  }
  e.stats = plant.integrator_stats();
  return e;
}

void expect_within(const Bound (&bounds)[6], PlantIntegrator integrator, int substeps) {
  for (const Bound& bound : bounds) {
    const std::string name = bound.scenario;
    SCOPED_TRACE(name);
    SystemParams p = scenario(name);
    if (substeps > 0) {
      p.plant.integrator = integrator;
      p.plant.substeps = substeps;
    }
    ASSERT_EQ(p.plant.integrator, integrator);
    ASSERT_LT(p.plant.substeps, kReferenceSubsteps);
    const Errors e = replay(p, commands_of(p));
    std::printf("%-20s max |q - q_ref| %.3g rad, |dq - dq_ref| %.3g rad/s, torque %.3g N*m; "
                "%.3f sub-steps a step, %.3f taken again\n",
                name.c_str(), e.q, e.dq, e.torque,
                static_cast<double>(e.stats.substeps) / static_cast<double>(p.steps),
                static_cast<double>(e.stats.rejected) / static_cast<double>(p.steps));
    EXPECT_LE(e.q, bound.q);
    EXPECT_LE(e.dq, bound.dq);
    EXPECT_LE(e.torque, bound.torque);
  }
}

TEST(PlantAccuracy, AsConfiguredEveryScenarioStaysWithinTheBoundOfTheFineStepReference) {
  expect_within(kDp5Bounds, PlantIntegrator::kDp5, 0);
}

TEST(PlantAccuracy, Rk4AtFourSubStepsStaysWithinItsBound) {
  expect_within(kRk4Bounds, PlantIntegrator::kRk4, 4);
}

}  // namespace
}  // namespace rfdi
