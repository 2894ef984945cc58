// Benchmarks (./deploy/bench.sh): the full in-process step and each component's step.
// Items per second of BM_FullStep* is simulated steps per second; the target is 250,000 on one
// core (250x real time).
#include <benchmark/benchmark.h>

#include "common/config/config.h"
#include "common/sim/simulation.h"

namespace rfdi {
namespace {

SystemParams scenario(const char* name) {
  ConfigBuilder b;
  b.add_file(std::string(RFDI_SOURCE_DIR) + "/deploy/scenarios/" + name + ".pbtxt");
  return b.build();
}

// Whole runs, so every phase (fault-free, detection, identification, classification) counts.
void run_scenario(benchmark::State& state, const char* name) {
  const SystemParams p = scenario(name);
  for (auto _ : state) {
    Simulation sim(p);
    sim.run();
    benchmark::DoNotOptimize(sim.steps_done());
  }
  state.SetItemsProcessed(state.iterations() * p.steps);
}
void BM_FullStep_FaultFree(benchmark::State& s) { run_scenario(s, "fault_free"); }
void BM_FullStep_PaperSaturated(benchmark::State& s) { run_scenario(s, "paper_saturated"); }
BENCHMARK(BM_FullStep_FaultFree)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FullStep_PaperSaturated)->Unit(benchmark::kMillisecond);

// Components, each fed the samples of a recorded paper_saturated run from 45 s on (all active).
struct Recorded {
  std::vector<JointSample> samples;
  std::vector<TorqueCommand> commands;
};
const Recorded& recorded() {
  static Recorded r = [] {
    Recorded out;
    Simulation sim(scenario("paper_saturated"));
    sim.run([&](const StepView& v) {
      if (v.sample.t >= 45.0) {
        out.samples.push_back(v.sample);
        out.commands.push_back(v.command);
      }
    });
    return out;
  }();
  return r;
}

void BM_Plant(benchmark::State& state) {
  const SystemParams p = scenario("paper_saturated");
  Plant plant(make_plant_robot(p), p.plant);
  const auto& rec = recorded();
  size_t i = 0;
  for (auto _ : state) {
    plant.step(rec.commands[i]);
    i = (i + 1) % rec.commands.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Plant);

void BM_Controller(benchmark::State& state) {
  const SystemParams p = scenario("paper_saturated");
  const auto model_ptr = make_estimator_model(p);
  const RobotModel& model = *model_ptr;
  Controller c(model, p.controller);
  const auto& rec = recorded();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(c.step(rec.samples[i]));
    i = (i + 1) % rec.samples.size();
  }
}
BENCHMARK(BM_Controller);

void BM_Detector(benchmark::State& state) {
  const SystemParams p = scenario("paper_saturated");
  const auto model_ptr = make_estimator_model(p);
  const RobotModel& model = *model_ptr;
  Detector d(model, p.detector);
  const auto& rec = recorded();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(d.step(rec.samples[i]));
    i = (i + 1) % rec.samples.size();
  }
}
BENCHMARK(BM_Detector);

void BM_Identifier(benchmark::State& state) {
  SystemParams p = scenario("paper_saturated");
  p.identifier.method = state.range(0) ? IdentifierMethod::kMomentumObserver
                                       : IdentifierMethod::kSeedObserver;
  const auto model_ptr = make_estimator_model(p);
  const RobotModel& model = *model_ptr;
  auto id = make_identifier(model, p.identifier);
  const auto& rec = recorded();
  id->start(rec.samples[0]);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(id->step(rec.samples[i]));
    i = (i + 1) % rec.samples.size();
  }
  state.SetLabel(std::string(identifier_method_name(id->method())));
}
BENCHMARK(BM_Identifier)->Arg(0)->Arg(1);

// The classifier's evaluation of one joint over a full 30 s window (it runs every 50 steps).
void BM_ClassifierEvaluate(benchmark::State& state) {
  const ClassifierParams cp = default_params().supervisor.classifier;
  Classifier c(1, cp);
  c.on_detection(0, 0, 0.0, 0.0);
  Vec tau(1), z(1), q(1), dq(1);
  for (int64_t k = 0; k < 31000; ++k) {
    tau[0] = std::sin(k * 1e-3);
    z[0] = 0.5 * tau[0];
    q[0] = dq[0] = 0.1;
    c.add(k, tau, z, q, dq);
  }
  for (auto _ : state) benchmark::DoNotOptimize(c.evaluate(0));
}
BENCHMARK(BM_ClassifierEvaluate)->Unit(benchmark::kMicrosecond);

// The classifier's cost per step, amortised: add() every step and evaluate() every
// classify_period_steps (50) steps, over a full 30 s window of one joint. Items: steps.
void BM_ClassifierPerStep(benchmark::State& state) {
  const SupervisorParams sp = default_params().supervisor;
  Classifier c(1, sp.classifier);
  c.on_detection(0, 0, 0.0, 0.0);
  Vec tau(1), z(1), q(1), dq(1);
  int64_t k = 0;
  auto add = [&] {
    tau[0] = std::sin(k * 1e-3);
    z[0] = 0.5 * tau[0];
    q[0] = dq[0] = 0.1;
    c.add(k, tau, z, q, dq);
    ++k;
  };
  while (k < 31000) add();
  for (auto _ : state) {
    add();
    if (k % sp.classify_period_steps == 0) benchmark::DoNotOptimize(c.evaluate(0));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ClassifierPerStep);

}  // namespace
}  // namespace rfdi

BENCHMARK_MAIN();
