// Faults injected into a running plant (rfdi/plant/inject) against the same faults configured;
// the plant's two-joint fast path against its general path.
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

// The WAM through RobotModel's general interface only (not a Wam2Model): the plant then takes its
// general path, mass_matrix() and nonlinear_effects() at every evaluation, sin and cos of q2 each
// time, M solved by LLT. A second computation of the same equations (eq. 26) for the fast path,
// which carries sin and cos from stage to stage and solves M in closed form.
class GeneralOnly final : public RobotModel {
 public:
  GeneralOnly(const Wam2Params& w, double smoothing) : wam_(w) {
    fd_ = wam_.viscous();
    fs_ = wam_.coulomb();
    set_coulomb_model(CoulombModel::kSmooth, smoothing);
  }
  int dof() const override { return 2; }
  std::string name() const override { return "wam2-general"; }
  void mass_matrix(const Vec& q, Mat& M) const override { wam_.mass_matrix(q, M); }
  void coriolis_matrix(const Vec& q, const Vec& dq, Mat& C) const override {
    wam_.coriolis_matrix(q, dq, C);
  }
  void mass_matrix_dot(const Vec& q, const Vec& dq, Mat& dM) const override {
    wam_.mass_matrix_dot(q, dq, dM);
  }
  void gravity(const Vec& q, Vec& g) const override { wam_.gravity(q, g); }
  std::unique_ptr<RobotModel> clone() const override {
    return std::make_unique<GeneralOnly>(wam_.params(), smoothing_speed_);
  }

 private:
  Wam2Model wam_;
};

TEST(PlantFastPath, EqualsTheGeneralPathToRounding) {
  // Every fault type, a brake that holds a joint (from 0.8 s), a power cut (from 1.2 s).
  for (const std::string spec : {"", "joint=2,type=free_swinging,onset=0.3", "joint=1,type=ramp,onset=0.3,slope=0.3",
                                 "joint=1,type=saturated,onset=0.3,tau_max=0.4", "joint=2,type=locked,onset=0.3"}) {
    SCOPED_TRACE(spec);
    const SystemParams p = params(spec.empty() ? std::vector<std::string>{} : std::vector<std::string>{spec});
    ASSERT_FALSE(p.plant_ideal);
    Plant fast(make_plant_robot(p), p.plant);
    Plant general(std::make_unique<GeneralOnly>(p.truth, p.coulomb_smoothing), p.plant);
    TorqueCommand cmd;
    cmd.tau = Vec::Zero(2);
    double max_q = 0, max_dq = 0, max_zeta = 0;
    for (int k = 0; k < 2000; ++k) {
      cmd.k = k;
      for (int i = 0; i < 2; ++i) cmd.tau[i] = 2.0 * std::sin(0.003 * k + i);
      cmd.brake[0] = k >= 800;
      cmd.power_off[1] = k >= 1200;
      fast.step(cmd);
      general.step(cmd);
      const PlantTruth& a = fast.truth();
      const PlantTruth& b = general.truth();
      ASSERT_EQ(a.held, b.held) << "step " << k;
      max_q = std::max(max_q, (a.q - b.q).cwiseAbs().maxCoeff());
      max_dq = std::max(max_dq, (a.dq - b.dq).cwiseAbs().maxCoeff());
      max_zeta = std::max({max_zeta, (a.zeta - b.zeta).cwiseAbs().maxCoeff(),
                           (a.brake_torque - b.brake_torque).cwiseAbs().maxCoeff()});
    }
    std::printf("fast against general path: |q| %.3g rad, |dq| %.3g rad/s, torque %.3g N*m\n",
                max_q, max_dq, max_zeta);
    EXPECT_LE(max_q, 1e-12);
    EXPECT_LE(max_dq, 1e-10);
    EXPECT_LE(max_zeta, 1e-10);
  }
}

}  // namespace
}  // namespace rfdi
