// Configuration: layering, origins in errors, the --set / --fault / --model-mismatch forms, the
// bounds of every field, and the schema and defaults file as the one declaration of each parameter.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "common/config/config.h"
#include "common/plant/plant.h"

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


// --- Bounds: every field bounded, so that a run is finite, fits in memory and stays finite ------

std::string build_error(const std::vector<std::string>& sets) {
  ConfigBuilder b;
  for (const auto& s : sets) b.set(s);
  return error_of([&] { (void)b.build(); });
}

void expect_rejected(const std::vector<std::string>& sets, const std::string& message) {
  const std::string e = build_error(sets);
  EXPECT_NE(e.find(message), std::string::npos) << "expected '" << message << "' in:\n" << e;
}

// The same for a builder already set up.
void expect_rejected(const ConfigBuilder& b, const std::string& message) {
  const std::string e = error_of([&] { (void)b.build(); });
  EXPECT_NE(e.find(message), std::string::npos) << "expected '" << message << "' in:\n" << e;
}

TEST(ConfigBounds, InvalidUtf8AndAbsurdLengthsInStringsAreRejectedWhenLoading) {
  // Found by mutation: such a string passed the loader and broke the JSON report after the run.
  for (const char* bad : {"\xff", "a\xc3", "\xc0\xaf", "\xed\xa0\x80", "\xf4\x90\x80\x80"}) {
    ConfigBuilder b;
    b.add_text(std::string("run { scenario: \"") + bad + "\" }", "utf8.pbtxt");
    const std::string e = error_of([&] { (void)b.build(); });
    EXPECT_NE(e.find("utf8.pbtxt:1: run.scenario: expected valid UTF-8 text"), std::string::npos)
        << e;
    EXPECT_TRUE(valid_utf8(e)) << "the message itself must be printable";
  }
  expect_rejected({"dds.profile_file=\xfe.xml"}, "dds.profile_file: expected valid UTF-8 text");
  expect_rejected({"run.scenario=" + std::string(129, 'x')},
                  "run.scenario: expected at most 128 bytes, got 129");
  expect_rejected({"dds.profile_file=" + std::string(5000, 'x')},
                  "dds.profile_file: expected at most 4096 bytes, got 5000");
  expect_rejected({"run.scenario=a\tb"}, "run.scenario: expected a printable name");
  // Valid UTF-8 passes.
  ConfigBuilder ok;
  ok.set("run.scenario=gelenk-\xc3\xa4-\xe2\x88\x9e");
  EXPECT_EQ(ok.build().scenario, "gelenk-\xc3\xa4-\xe2\x88\x9e");
  EXPECT_TRUE(valid_utf8("\xf0\x9f\xa4\x96"));
  EXPECT_FALSE(valid_utf8("\xf0\x9f\xa4"));
}

TEST(ConfigBounds, TheStepIsWithinWhatThePlantAndTheDesignSupport) {
  // 1e-9: an int overflow in the classifier's window (exit 1); 1e-300: 0 steps, exit 0;
  // 1e-12: a run that never ends. All rejected by run.dt_s's bounds, naming them.
  for (const char* dt : {"1e-9", "1e-300", "1e-12", "0", "-0.001", "0.02", "inf", "nan"}) {
    const std::string e = build_error({std::string("run.dt_s=") + dt});
    EXPECT_NE(e.find("--set 'run.dt_s=" + std::string(dt) + "': run.dt_s: expected "),
              std::string::npos)
        << e;
  }
  expect_rejected({"run.dt_s=1e-9"}, "expected a value in [1e-05, 0.01]");
  // The bounds themselves are fine; at 100 Hz the plant needs finer sub-steps for its friction
  // (0.01 / 4 s against 3239 1/s is 8.1; DP5 needs at most 2.97, so 16 sub-steps, a power of
  // two; RK4 2.5, so 13).
  ConfigBuilder fast;
  fast.set("run.dt_s=1e-5");
  fast.set("run.duration_s=1");
  // At 100 kHz the 30 s window is 300000 samples of decimation 10: over the bound.
  EXPECT_NE(error_of([&] { (void)fast.build(); }).find("a window of 300000 samples"),
            std::string::npos);
  fast.set("supervisor.classifier.decimation=1000");
  EXPECT_NO_THROW((void)fast.build());
  ConfigBuilder slow;
  slow.set("run.dt_s=0.01");
  expect_rejected(slow, "expected substeps >= 16");
  slow.set("plant.substeps=13");
  expect_rejected(slow, "plant.substeps: DP5 halves its sub-step: expected a power of two, got 13");
  slow.set("plant.substeps=16");
  EXPECT_NO_THROW((void)slow.build());
  slow.set("plant.integrator=RK4");
  slow.set("plant.substeps=12");
  expect_rejected(slow, "RK4 needs at most 2.5: expected substeps >= 13");
  slow.set("plant.substeps=13");
  EXPECT_NO_THROW((void)slow.build());
}

TEST(ConfigBounds, StepsOfARunAreBoundedAndAtLeastOne) {
  expect_rejected({"run.duration_s=1e-4"}, "run.duration_s: expected 1 to 1e+09 steps");
  expect_rejected({"run.dt_s=1e-5", "run.duration_s=1e6"}, "run.duration_s: expected 1 to 1e+09");
  expect_rejected({"run.duration_s=nan"}, "run.duration_s: expected a finite number, got nan");
  ConfigBuilder b;
  b.set("run.duration_s=0.001");
  EXPECT_EQ(b.build().steps, 1);
}

TEST(ConfigBounds, TheClassifiersWindowIsBoundedInSamplesAndMemory) {
  // dt 1e-5, decimation 1, a 3600 s window: 3.6e8 samples, some 30 GB, before the run started.
  const std::string e = build_error({"run.dt_s=1e-5", "run.duration_s=1",
                                     "supervisor.classifier.decimation=1",
                                     "supervisor.classifier.max_window_s=3600"});
  EXPECT_NE(e.find("supervisor.classifier.max_window_s: a window of 3.6e+08 samples"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("expected at most 100000 samples"), std::string::npos) << e;
  // What the default run allocates, and the estimate's own arithmetic: 30 s / (1 ms x 10) =
  // 3000 samples, plus one, of five doubles per joint and a double and an int of workspace.
  const SystemParams p = default_params();
  EXPECT_DOUBLE_EQ(estimated_run_bytes(p), 3001.0 * (2 * 5 * 8 + 4 + 8));
  expect_rejected({"supervisor.classifier.locked_min_window_s=40"},
                  "max_window_s: expected at least locked_min_window_s (40");
}

TEST(ConfigBounds, TheReleaseProbeIsSizedFromFrictionAndUnderTheTorqueLimit) {
  expect_rejected({"controller.torque_limit=1.5,15"},
                  "supervisor.release_probe_fs: the probe of joint 1 (2.25369 N*m) must be below "
                  "controller.torque_limit (1.5");
  expect_rejected({"robot.fs=0,0.7"}, "robot.fs: the release probe is sized from f_s");
  expect_rejected({"supervisor.release_probe_fs=1"}, "supervisor.release_probe_fs: expected above 1");
  expect_rejected({"supervisor.release_probe_min_fs=1.5"},
                  "supervisor.release_probe_min_fs: expected below release_probe_fs");
  // No probe: neither applies.
  ConfigBuilder b;
  b.set("supervisor.release_probe_fs=0");
  b.set("robot.fs=0,0.7");
  b.set("controller.torque_limit=1.5,15");
  EXPECT_NO_THROW((void)b.build());
}

TEST(ConfigBounds, SensorNoiseStaysFinite) {
  // 1e308 counts of noise turned the simulation to NaN and left the detector blind, exit 0.
  expect_rejected({"plant.sensors.noise_counts=1e308"},
                  "plant.sensors.noise_counts: expected a value in [0, 100]");
  expect_rejected({"plant.sensors.noise_scale=1e300"}, "plant.sensors.noise_scale: expected a value");
  // Within both bounds, the noise itself in rad is bounded: 100 counts x 100 of a coarse encoder.
  expect_rejected({"plant.sensors.noise_counts=100", "plant.sensors.noise_scale=100"},
                  "rad of position noise on joint 1; expected at most 0.01 rad");
  expect_rejected({"plant.sensors.gear_ratio=1e-300,28"},
                  "plant.sensors.gear_ratio: noise_scale / (encoder_counts x gear_ratio) makes one count");
  // A NUL reaches a string through the text format's escapes only.
  ConfigBuilder nul;
  nul.add_text("dds { profile_file: \"a\\000b\" }", "nul.pbtxt");
  EXPECT_NE(error_of([&] { (void)nul.build(); }).find("dds.profile_file: expected text without NUL"),
            std::string::npos);
  // A tiny scale is a tiny scale (the quantum and the noise scale with it), not 0.
  ConfigBuilder b;
  b.set("plant.sensors.noise_scale=1e-7");
  const SystemParams p = b.build();
  const double count = 2 * M_PI / (4096.0 * 42);
  EXPECT_DOUBLE_EQ(p.plant.sensors.quantum[0], 1e-7 * count);
  EXPECT_DOUBLE_EQ(p.plant.sensors.noise_std[0], 1e-7 * 0.5 * count);
}

TEST(ConfigBounds, TheFinestSubStepMustResolveFrictionAndBrake) {
  // f_s / v_s = 1.5 / 1e-5 N*m*s/rad on an inertia of ~0.18 kg*m^2: a 0.125 ms sub-step is far
  // beyond either method's stability interval; the message says how many sub-steps it would take.
  const std::string e = build_error({"plant.coulomb_smoothing=1e-5"});
  EXPECT_NE(e.find("plant.substeps: the finest sub-step of run.dt_s / substeps = 0.000125 s"),
            std::string::npos)
      << e;
  // 425220 1/s: 1e-3 / 2.97 * 425220 = 143 sub-steps, the next power of two 256.
  EXPECT_NE(e.find("DP5 needs at most 2.97: expected substeps >= 256"), std::string::npos) << e;
  ConfigBuilder b;
  b.set("plant.coulomb_smoothing=1e-5");
  b.set("plant.substeps=256");
  EXPECT_NO_THROW((void)b.build());
  // RK4 at 128: 1e-3 / 2.5 * 425220 = 171.
  b.set("plant.integrator=RK4");
  b.set("plant.substeps=128");
  expect_rejected(b, "RK4 needs at most 2.5: expected substeps >= 171");
  b.set("plant.substeps=171");
  EXPECT_NO_THROW((void)b.build());
  // Narrower still, no sub-step count within the field's bound will do, and the message says so.
  expect_rejected({"plant.coulomb_smoothing=1e-7"}, "more sub-steps than plant.substeps allows (512)");
  // The defaults: 952 1/s over 0.178 kg*m^2 at 0.125 ms is 0.67, within 2.97.
  EXPECT_NO_THROW((void)default_params());
}

TEST(ConfigBounds, ThePlantNamesItsIntegrator) {
  expect_rejected({"plant.integrator=INTEGRATOR_UNSPECIFIED"},
                  "plant.integrator: expected one of RK4, DP5");
  EXPECT_NE(error_of([] { ConfigBuilder().set("plant.integrator=EULER"); })
                .find("Unknown enumeration value of \"EULER\" for field \"integrator\""),
            std::string::npos);
}

TEST(ConfigBounds, TheEstimatorsExplicitEulerIsStable) {
  expect_rejected({"identifier.k0=3000,80"}, "identifier.k0: expected (k0 + 1) run.dt_s < 2");
  expect_rejected({"identifier.momentum_gain=150,2500"},
                  "expected momentum_gain run.dt_s < 2 (explicit Euler), got 2.5 on joint 2");
}

TEST(ConfigBounds, TheHeartbeatPeriodsAreOrdered) {
  const SystemParams d = ConfigBuilder().build();
  EXPECT_DOUBLE_EQ(d.heartbeat_period_s, 0.010);
  EXPECT_DOUBLE_EQ(d.streaming_heartbeat_period_s, 0.100);
  // At or below the heartbeat period: every beat at that period.
  ConfigBuilder b;
  b.set("dds.streaming_heartbeat_period_ms=5");
  EXPECT_DOUBLE_EQ(b.build().streaming_heartbeat_period_s, 0.010);
  // A heartbeat period above the default streaming one is still a valid configuration.
  ConfigBuilder slow;
  slow.set("dds.heartbeat_period_ms=200");
  slow.set("dds.service_timeout_ms=1000");
  EXPECT_DOUBLE_EQ(slow.build().streaming_heartbeat_period_s, 0.200);
  expect_rejected({"dds.streaming_heartbeat_period_ms=20000"}, "dds.streaming_heartbeat_period_ms");
  expect_rejected({"dds.streaming_heartbeat_period_ms=0"}, "dds.streaming_heartbeat_period_ms");
}

TEST(ConfigBounds, ListsAndRulesAreBounded) {
  ConfigBuilder b;
  std::string many;
  for (int i = 0; i < 65; ++i) many += "faults { joint: 1 type: LOCKED onset_s: 1 }\n";
  b.add_text(many, "many.pbtxt");
  EXPECT_NE(error_of([&] { (void)b.build(); }).find("faults: expected at most 64 entries"),
            std::string::npos);
  ConfigBuilder twice;
  twice.add_text("supervisor { responses { fault_class: CLASS_RAMP action: NONE severity: INFO }"
                 " responses { fault_class: CLASS_RAMP action: DERATE severity: INFO } }",
                 "twice.pbtxt");
  EXPECT_NE(error_of([&] { (void)twice.build(); }).find("a second rule for CLASS_RAMP"),
            std::string::npos);
  expect_rejected({"plant.command_miss_limit=0"}, "plant.command_miss_limit: expected a value in [1,");
  const std::string big(kMaxConfigBytes + 1, ' ');
  EXPECT_NE(error_of([&] { ConfigBuilder().add_text(big, "big.pbtxt"); }).find("big.pbtxt: "),
            std::string::npos);
}

TEST(ConfigBounds, SetTakesOneValueNotMoreText) {
  ConfigBuilder b;
  // Text-format injection through a value: it would set run.dt_s under detector.beta's flag.
  EXPECT_NE(error_of([&] { b.set("detector.beta=1 } run { dt_s: 1e-9"); })
                .find("'beta' expects one value"),
            std::string::npos);
  EXPECT_NE(error_of([&] { b.set("detector.mu=0.1;0.2"); }).find("values separated by commas"),
            std::string::npos);
}

TEST(ConfigBounds, FaultSpecsRejectWhatCannotBeAJoint) {
  ConfigBuilder b;
  EXPECT_NE(error_of([&] { b.add_fault("joint=1e300,type=ramp"); }).find("joint expects a joint"),
            std::string::npos);
  EXPECT_NE(error_of([&] { b.add_fault("joint=1,joint=2,type=ramp"); }).find("joint given twice"),
            std::string::npos);
  EXPECT_NE(error_of([&] { b.add_fault("joint=1,type=\xff\xfe"); }).find("unknown fault type '\\xFF\\xFE'"),
            std::string::npos);
  b.add_fault("joint=1,type=ramp,onset=5,slope=1e3");
  EXPECT_NE(error_of([&] { (void)b.build(); }).find("faults[0].slope: expected a value in [-100, 100]"),
            std::string::npos);
  ConfigBuilder late;
  late.add_fault("joint=1,type=ramp,onset=100");
  EXPECT_NE(error_of([&] { (void)late.build(); }).find("faults[0].onset_s: expected an onset within the run"),
            std::string::npos);
}

// --- Each parameter declared once -------------------------------------------------------------

namespace pb = google::protobuf;

// Calls f(field, path, in_list) for every field of the schema under `d`.
void each_field(const pb::Descriptor* d, const std::string& prefix, bool in_list,
                const std::function<void(const pb::FieldDescriptor*, const std::string&, bool)>& f) {
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* fd = d->field(i);
    const std::string path = prefix.empty() ? fd->name() : prefix + "." + fd->name();
    f(fd, path, in_list);
    if (fd->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      each_field(fd->message_type(), path, in_list || fd->is_repeated(), f);
    }
  }
}

TEST(ConfigSchema, EveryFieldIsBoundedAndSetByTheDefaults) {
  // A field added to the schema without bounds, or without a default in defaults.pbtxt, fails
  // here: the defaults file and the schema are the one declaration of every parameter.
  config::Config defaults;
  ASSERT_TRUE(pb::TextFormat::ParseFromString(kDefaultsText, &defaults));
  int numeric = 0;
  each_field(config::Config::descriptor(), "", false,
             [&](const pb::FieldDescriptor* f, const std::string& path, bool in_list) {
               const config::Bounds& b = f->options().GetExtension(config::bounds);
               const auto t = f->cpp_type();
               if (t == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
                 if (f->is_repeated()) {
                   EXPECT_TRUE(b.has_max_count()) << path << ": no max_count";
                 }
                 return;
               }
               if (f->is_repeated()) {
                 EXPECT_TRUE(b.per_joint()) << path << ": a list, not per joint";
               }
               if (t != pb::FieldDescriptor::CPPTYPE_BOOL && t != pb::FieldDescriptor::CPPTYPE_ENUM &&
                   t != pb::FieldDescriptor::CPPTYPE_STRING) {
                 ++numeric;
                 EXPECT_TRUE(b.has_min() && b.has_max()) << path << ": no bounds";
                 EXPECT_LT(b.min(), b.max()) << path;
               }
               if (in_list) return;  // faults and rules: their fields are optional
               // Set by defaults.pbtxt: walk to the field through its messages.
               const pb::Message* m = &defaults;
               std::stringstream ps(path);
               std::vector<std::string> parts;
               for (std::string p; std::getline(ps, p, '.');) parts.push_back(p);
               for (size_t i = 0; i + 1 < parts.size(); ++i) {
                 const auto* g = m->GetDescriptor()->FindFieldByName(parts[i]);
                 ASSERT_TRUE(m->GetReflection()->HasField(*m, g)) << parts[i] << " not in the defaults";
                 m = &m->GetReflection()->GetMessage(*m, g);
               }
               const bool set = f->is_repeated() ? m->GetReflection()->FieldSize(*m, f) > 0
                                                 : m->GetReflection()->HasField(*m, f);
               EXPECT_TRUE(set) << path << " has no value in deploy/config/defaults.pbtxt";
             });
  EXPECT_GT(numeric, 80);
  EXPECT_EQ(config::Config::descriptor()
                ->FindFieldByName("faults")
                ->options()
                .GetExtension(config::bounds)
                .max_count(),
            Plant::kMaxFaults);
}

TEST(ConfigSchema, TheBuildLeavesNoParameterUnset) {
  // The parameter structs hold no defaults (NaN, -1, empty): whatever build() does not set shows.
  EXPECT_EQ(unset_params(default_params()), "");
  ConfigBuilder ideal;
  ideal.set("plant.sensors.ideal=true");
  ideal.set("plant.ideal=true");
  EXPECT_EQ(unset_params(ideal.build()), "");
  SystemParams blank;
  EXPECT_NE(unset_params(blank).find("dt"), std::string::npos);
  EXPECT_TRUE(std::isnan(ClassifierParams{}.locked_min_window_s));
  EXPECT_TRUE(std::isnan(SensorParams{}.velocity_cutoff_hz));
}

TEST(ConfigSchema, TheDefaultsInForceAreTheFilesValues) {
  // The values that drifted between five copies: the file's are the ones in force.
  const SystemParams p = default_params();
  EXPECT_DOUBLE_EQ(p.plant.sensors.velocity_cutoff_hz, 10.0);  // plant.h said 25
  EXPECT_DOUBLE_EQ(p.supervisor.candidate_min_probability, 0.03);  // supervisor.h said 0.01
  // The travel limit is derived from the sensors: 3 counts plus the noise span over the window's
  // 3000 samples, 2 sqrt(2 ln 3000) sigma (classifier.h said 5e-4).
  const double count1 = 2 * M_PI / (4096.0 * 42);
  const double span = 2 * std::sqrt(2 * std::log(3000.0));
  EXPECT_NEAR(p.supervisor.classifier.locked_max_travel[0], 3 * count1 + span * 0.5 * count1 + 1e-6,
              1e-12);
  // Every classifier parameter is configurable, locked_min_window_s included.
  ConfigBuilder b;
  b.set("supervisor.classifier.locked_min_window_s=1.5");
  EXPECT_DOUBLE_EQ(b.build().supervisor.classifier.locked_min_window_s, 1.5);
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// For every value of a configuration enum: UNSPECIFIED throws, every other value maps, each to a
// different core value, whose name is the configuration's (an independent truth: the names).
template <typename C, typename F, typename N>
void expect_table(const pb::EnumDescriptor* d, F to_core, N core_name, const std::string& strip) {
  std::set<std::string> seen;
  for (int i = 0; i < d->value_count(); ++i) {
    const auto* v = d->value(i);
    const auto c = static_cast<C>(v->number());
    if (v->number() == 0) {
      EXPECT_THROW((void)to_core(c), ConfigError) << v->name();
      continue;
    }
    std::string name = lower(v->name());
    if (name.rfind(strip, 0) == 0) name = name.substr(strip.size());
    const std::string core = core_name(to_core(c));
    EXPECT_EQ(core, name) << d->name() << " " << v->name();
    EXPECT_TRUE(seen.insert(core).second) << core << " twice";
  }
}

TEST(ConfigSchema, EnumsMapToTheCoreByExplicitTablesOverAllTheirValues) {
  expect_table<config::FaultType>(
      config::FaultType_descriptor(), core_fault_type,
      [](FaultType t) { return std::string(fault_type_name(t)); }, "");
  expect_table<config::FaultClass>(
      config::FaultClass_descriptor(), core_fault_class,
      [](FaultClass c) { return std::string(fault_class_name(c)); }, "class_");
  expect_table<config::Action>(
      config::Action_descriptor(), core_action,
      [](Action a) { return std::string(action_name(a)); }, "");
  expect_table<config::Severity>(
      config::Severity_descriptor(), core_severity,
      [](Severity s) { return std::string(severity_name(s)); }, "");
  expect_table<config::IdentifierMethod>(
      config::IdentifierMethod_descriptor(), core_identifier_method,
      [](IdentifierMethod m) { return std::string(identifier_method_name(m)); }, "");
  expect_table<config::PlantIntegrator>(
      config::PlantIntegrator_descriptor(), core_plant_integrator,
      [](PlantIntegrator m) { return std::string(m == PlantIntegrator::kRk4 ? "rk4" : "dp5"); }, "");
  expect_table<config::IdentifierStart>(
      config::IdentifierStart_descriptor(), core_identifier_always_on,
      [](bool on) { return std::string(on ? "always" : "at_detection"); }, "");
  // And the rules of the defaults are the README's table.
  const SystemParams p = default_params();
  EXPECT_EQ(p.supervisor.rules[static_cast<int>(FaultClass::kRamp)].action, Action::kCutBrakeStop);
  EXPECT_EQ(p.supervisor.rules[static_cast<int>(FaultClass::kSaturated)].severity, Severity::kWarning);
  EXPECT_EQ(p.supervisor.rules[static_cast<int>(FaultClass::kLocked)].action,
            Action::kContinueHealthy);
}

// The systemd units schedule each service as the configuration's realtime { } does, so that the
// process starts under what it will set for itself, and may set it (LimitRTPRIO). The CPUs they
// leave to the service: a CPUAffinity= the host cannot give keeps a unit from starting.
std::map<std::string, std::string> unit_settings(const std::string& service) {
  std::ifstream f("deploy/systemd/rfdi-" + service + ".service");
  EXPECT_TRUE(f.good()) << service;
  std::map<std::string, std::string> out;
  std::string line;
  while (std::getline(f, line)) {
    const size_t eq = line.find('=');
    if (line.empty() || line[0] == '#' || eq == std::string::npos) continue;
    out[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return out;
}

TEST(SystemdUnits, ScheduleEachServiceAsTheConfigurationDoes) {
  const RealtimeParams rt = default_params().realtime;
  for (const std::string service : {"plant", "controller"}) {
    SCOPED_TRACE(service);
    auto u = unit_settings(service);
    EXPECT_EQ(u["CPUSchedulingPolicy"], "fifo");
    EXPECT_EQ(u["CPUSchedulingPriority"], std::to_string(rt.priority));
    EXPECT_EQ(u.count("CPUAffinity"), 0u) << "the service pins itself (realtime { cpus })";
    EXPECT_GE(std::stoi(u["LimitRTPRIO"]), service == "plant" ? rt.loop_priority : rt.priority);
    EXPECT_EQ(u["LimitMEMLOCK"], "infinity");
  }
  for (const std::string service : {"detector", "identifier", "supervisor", "recorder"}) {
    SCOPED_TRACE(service);
    auto u = unit_settings(service);
    EXPECT_EQ(u.count("CPUAffinity"), 0u) << "the service pins itself (realtime { watch_cpus })";
    EXPECT_GE(std::stoi(u["LimitRTPRIO"]), rt.watch_priority);
    EXPECT_EQ(u["LimitMEMLOCK"], "infinity");
  }
}

}  // namespace
}  // namespace rfdi
