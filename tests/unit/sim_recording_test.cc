// rfdi sim's recording (common/record/sim_recording.h) against the simulation it recorded: every
// channel there with its schema, one state, truth, torque, residual, signature and status a step,
// the supervisor's events as it issued them, and the samples decoding to what the simulation
// computed.
#include "common/record/sim_recording.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>

#include "common/config/config.h"
#include "common/dds/names.h"

namespace rfdi::record {
namespace {

SystemParams free_swinging_at_3s() {
  ConfigBuilder b;
  b.add_file("deploy/scenarios/paper_free_swinging.pbtxt");  // run from the source tree
  b.set("run.duration_s=5");
  b.add_fault("joint=1,type=free_swinging,onset=3");
  return b.build();
}

class SimRecordingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/rfdi-simrec-test-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { std::system(("rm -rf " + dir_).c_str()); }
  std::string dir_;
};

TEST_F(SimRecordingTest, EveryStepAndEventIsRecordedAsTheSimulationComputedIt) {
  const SystemParams p = free_swinging_at_3s();
  const std::string path = dir_ + "/sim.mcap";
  std::vector<Vec> q;
  std::vector<int64_t> command_steps;
  Simulation sim(p);
  {
    RunInfo info{"sim", "simulated", "# the configuration\n", {{"scenario", p.scenario}}, 0};
    Writer w(path, info);
    SimRecorder rec(w, p);
    sim.run([&](const StepView& v) {
      rec.step(v, sim);
      q.push_back(v.sample.q);
      if (v.supervised.command) command_steps.push_back(v.sample.k);
    });
    w.finish("{\"steps\": " + std::to_string(sim.steps_done()) + "}\n", rec.last_ns());
  }
  std::vector<msg::JointState> states;
  std::vector<msg::Alert> alerts;
  std::vector<msg::FaultDiagnosis> diagnoses;
  std::vector<uint64_t> state_times;
  const mcap::Scan s = mcap::scan_file(path, [&](const mcap::MessageView& m) {
    if (m.channel == static_cast<uint16_t>(Channel::kState)) {
      ASSERT_TRUE(decode(m, states.emplace_back()));
      state_times.push_back(m.log_ns);
      EXPECT_EQ(m.publish_ns, m.log_ns);
    } else if (m.channel == static_cast<uint16_t>(Channel::kAlert)) {
      ASSERT_TRUE(decode(m, alerts.emplace_back()));
    } else if (m.channel == static_cast<uint16_t>(Channel::kDiagnosis)) {
      ASSERT_TRUE(decode(m, diagnoses.emplace_back()));
    }
  });
  ASSERT_TRUE(s.complete) << s.stopped;
  EXPECT_TRUE(s.problems.empty()) << s.problems.front();
  // Every topic a channel, each with the IDL as its omgidl schema named by its type.
  ASSERT_EQ(s.channels.size(), kChannels);
  for (const auto& c : channel_specs()) {
    const mcap::ChannelInfo* ch = find_channel(s, c.id);
    ASSERT_NE(ch, nullptr) << c.topic;
    EXPECT_EQ(ch->message_encoding, "cdr");
    const mcap::SchemaInfo& schema = s.schemas.at(ch->schema_id);
    EXPECT_EQ(schema.name, c.type);
    EXPECT_EQ(schema.encoding, "omgidl");
    EXPECT_EQ(schema.data, idl_text());
  }
  EXPECT_NE(std::string(idl_text()).find("struct JointState"), std::string::npos);
  const auto count = [&](Channel c) { return s.counts.at(static_cast<uint16_t>(c)); };
  const auto steps = static_cast<uint64_t>(p.steps);
  for (Channel c : {Channel::kState, Channel::kTruth, Channel::kTorque, Channel::kResidual,
                    Channel::kSignature, Channel::kStatus}) {
    EXPECT_EQ(count(c), steps) << spec(c).topic;
  }
  EXPECT_EQ(count(Channel::kHealth), 0u);
  EXPECT_EQ(count(Channel::kDiagnosis), sim.supervisor().diagnoses().size());
  EXPECT_EQ(count(Channel::kAlert), sim.supervisor().alerts().size());
  EXPECT_EQ(count(Channel::kAccommodation), command_steps.size());
  EXPECT_GE(count(Channel::kDetection), 1u);  // joint 1, after 3 s
  ASSERT_GE(sim.supervisor().diagnoses().size(), 1u);
  // The samples: the state at k is the simulation's, at its simulated time.
  ASSERT_EQ(states.size(), steps);
  for (size_t k = 0; k < states.size(); k += 97) {
    EXPECT_EQ(states[k].k(), static_cast<int64_t>(k));
    EXPECT_EQ(state_times[k], static_cast<uint64_t>(std::llround(k * p.dt * 1e9)));
    ASSERT_EQ(states[k].q().size(), 2u);
    EXPECT_EQ(states[k].q()[0], q[k][0]);
    EXPECT_EQ(states[k].q()[1], q[k][1]);
  }
  ASSERT_EQ(alerts.size(), sim.supervisor().alerts().size());
  for (size_t i = 0; i < alerts.size(); ++i) {
    EXPECT_EQ(alerts[i].id(), sim.supervisor().alerts()[i].id);
    EXPECT_EQ(alerts[i].text().to_string(), sim.supervisor().alerts()[i].text);
    EXPECT_EQ(alerts[i].source().to_string(), dds::service::kSupervisor);
  }
  ASSERT_EQ(diagnoses.size(), sim.supervisor().diagnoses().size());
  EXPECT_EQ(diagnoses[0].joint(), 1);
  EXPECT_EQ(diagnoses[0].k(), sim.supervisor().diagnoses()[0].k);
  // The run's configuration first, the report last; the versions in the metadata.
  ASSERT_EQ(s.attachments.size(), 2u);
  EXPECT_EQ(s.attachments[0].name, "config.pbtxt");
  EXPECT_EQ(s.attachments[1].name, "report.json");
  EXPECT_EQ(s.attachments[1].data, "{\"steps\": " + std::to_string(steps) + "}\n");
  ASSERT_EQ(s.metadata.size(), 1u);
  EXPECT_EQ(s.metadata[0].name, "rfdi");
  EXPECT_EQ(s.metadata[0].values.at("time_base"), "simulated");
  EXPECT_EQ(s.metadata[0].values.at("scenario"), "paper_free_swinging");
  EXPECT_EQ(s.metadata[0].values.at("fastdds_version").substr(0, 3), "2.9");
  EXPECT_EQ(s.metadata[0].values.at("rfdi_version"), rfdi_version());
  EXPECT_FALSE(std::string(rfdi_commit()).empty());
}

}  // namespace
}  // namespace rfdi::record
