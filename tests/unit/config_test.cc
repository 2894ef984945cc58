// Configuration: layering, origins in errors, and the --set / --fault / --model-mismatch forms.
#include <gtest/gtest.h>

#include "common/config/config.h"

namespace rfdi {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, DefaultsAreTheSeedsValues) {
  const SystemParams p = ConfigBuilder().build();
  EXPECT_DOUBLE_EQ(p.detector.alpha, 1.0);
  EXPECT_DOUBLE_EQ(p.detector.beta, 150.0);
  EXPECT_DOUBLE_EQ(p.detector.mu[0], 0.0375);
  EXPECT_DOUBLE_EQ(p.detector.mu[1], 0.0132);
  ConfigBuilder paper;
  paper.add_file("deploy/scenarios/paper_ramp.pbtxt");
  const SystemParams q = paper.build();
  EXPECT_DOUBLE_EQ(q.detector.mu[0], 0.0375);
  EXPECT_DOUBLE_EQ(q.detector.mu[1], 0.0132);
  EXPECT_EQ(q.identifier_always_on, false);
  EXPECT_DOUBLE_EQ(p.identifier.k0[0], 80.0);
  EXPECT_DOUBLE_EQ(p.identifier.k1[1], 100.0);
  EXPECT_DOUBLE_EQ(p.model.p1, 1.35);
  EXPECT_EQ(p.steps, 60000);
}

TEST(Config, LaterLayersWinAndListsAreReplaced) {
  ConfigBuilder b;
  b.add_text("detector { mu: [0.1, 0.2] beta: 100 }", "a.pbtxt");
  b.add_text("detector { mu: [0.3, 0.4] }", "b.pbtxt");
  b.set("detector.beta=120");
  const SystemParams p = b.build();
  EXPECT_DOUBLE_EQ(p.detector.mu[0], 0.3);
  EXPECT_EQ(p.detector.mu.size(), 2);
  EXPECT_DOUBLE_EQ(p.detector.beta, 120.0);
  EXPECT_EQ(b.origin("detector.mu"), "b.pbtxt:1");
  EXPECT_EQ(b.origin("detector.beta"), "--set 'detector.beta=120'");
}

TEST(Config, ErrorsNameFileLineFieldAndExpectation) {
  ConfigBuilder b;
  b.add_text("run { scenario: \"x\" }\ndetector {\n  mu: [0.1]\n}\n", "bad.pbtxt");
  const std::string e = error_of([&] { (void)b.build(); });
  EXPECT_NE(e.find("bad.pbtxt:3: detector.mu: expected 2 values (one per joint), got 1"),
            std::string::npos)
      << e;
}

TEST(Config, MalformedTextNamesLineAndColumn) {
  ConfigBuilder b;
  const std::string e = error_of([&] { b.add_text("detector {\n  betta: 1\n}\n", "x.pbtxt"); });
  EXPECT_NE(e.find("x.pbtxt:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("betta"), std::string::npos) << e;
}

TEST(Config, NonFiniteValuesAreRejected) {
  ConfigBuilder b;
  b.set("detector.beta=nan");
  const std::string e = error_of([&] { (void)b.build(); });
  EXPECT_NE(e.find("detector.beta: expected a finite number"), std::string::npos) << e;
}

TEST(Config, SetRejectsUnknownPathsAndBadValues) {
  ConfigBuilder b;
  EXPECT_NE(error_of([&] { b.set("detector.muu=1"); }).find("has no field 'muu'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { b.set("detector.beta=abc"); }).find("detector.beta=abc"),
            std::string::npos);
  EXPECT_NE(error_of([&] { b.set("detector"); }).find("expected PATH=VALUE"), std::string::npos);
}

TEST(Config, FaultSpecsTakeTheSeedsParametersAndReplaceTheFiles) {
  ConfigBuilder b;
  b.add_file("deploy/scenarios/paper_ramp.pbtxt");
  b.add_fault("joint=2,type=saturated,onset=10");
  const SystemParams p = b.build();
  ASSERT_EQ(p.plant.faults.size(), 1u);
  EXPECT_EQ(p.plant.faults[0].joint, 1);
  EXPECT_EQ(p.plant.faults[0].type, FaultType::kSaturated);
  EXPECT_DOUBLE_EQ(p.plant.faults[0].tau_max, 0.66);
  EXPECT_DOUBLE_EQ(p.plant.faults[0].onset_s, 10.0);
}

TEST(Config, BadFaultSpecsAreNamed) {
  ConfigBuilder b;
  EXPECT_NE(error_of([&] { b.add_fault("joint=1,type=wobbly"); }).find("unknown fault type 'wobbly'"),
            std::string::npos);
  EXPECT_NE(error_of([&] { b.add_fault("type=ramp"); }).find("missing joint"), std::string::npos);
  EXPECT_NE(error_of([&] { b.add_fault("joint=1,type=ramp,onset=x"); }).find("onset expects"),
            std::string::npos);
  EXPECT_NE(error_of([&] { b.add_fault("joint=1,type=ramp,tau_max=1"); }).find("saturated only"),
            std::string::npos);
  b.add_fault("joint=3,type=ramp,onset=1");
  EXPECT_NE(error_of([&] { (void)b.build(); }).find("faults[0].joint: expected a joint in 1..2, got 3"),
            std::string::npos);
}

TEST(Config, ModelMismatchScalesTheTruthOnly) {
  ConfigBuilder b;
  b.add_mismatch("p1=1.1");
  const SystemParams p = b.build();
  EXPECT_DOUBLE_EQ(p.truth.p1, 1.35 * 1.1);
  EXPECT_DOUBLE_EQ(p.model.p1, 1.35);
  EXPECT_NE(error_of([&] { b.add_mismatch("p9=1"); }).find("NAME one of"), std::string::npos);
}

}  // namespace
}  // namespace rfdi
