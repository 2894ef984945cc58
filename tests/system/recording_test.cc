// Recordings (--record) checked by an independent reader: tests/mcap-reader/check_recording.mjs,
// the TypeScript MCAP library and OMG IDL decoder (installed by npm into the build tree, the
// ctest fixture mcap_reader), reads what `rfdi sim --record` and `rfdi run --record` wrote and
// checks it against the run's own report and trace; a lockstep run's recording holds the same
// bytes as the in-process simulation's; a recording cut off (by a truncation, by a killed
// recorder) reads up to its last whole chunk, and `rfdi mcap-info` says where it stops.
// The tests that start services use the system fixture (own domain, no survivors, no shared
// memory left) and run one at a time (RUN_SERIAL).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "common/record/mcap_reader.h"
#include "tests/system/harness.h"

namespace {

using namespace rfdi::systest;
namespace mcap = rfdi::mcap;

// The seed's free-swinging experiment (joint 1) brought forward to 2 s of a 4 s run: a
// detection, diagnoses and alerts in 4000 steps.
const std::vector<std::string> kScenario = {
    "--config",   "deploy/scenarios/paper_free_swinging.pbtxt",
    "--fault",    "joint=1,type=free_swinging,onset=2",
    "--duration", "4"};
constexpr int kSteps = 4000;

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

class Recording : public System {
 protected:
  // The recordings are megabytes: kept only when the test failed.
  void TearDown() override {
    System::TearDown();
    if (!HasFailure()) std::filesystem::remove_all(dir_);
  }

  // The independent reader on `args`; its exit status (its output is in dir_/NAME.out).
  int reader(const std::vector<std::string>& args, const std::string& name) {
    const std::string script = bin_dir() + "/mcap-reader/check_recording.mjs";
    return wait_for(start(with({"/usr/bin/env", "node", script}, args), dir_ + "/" + name + ".out"),
                    300s);
  }
  std::string out(const std::string& name) const { return slurp(dir_ + "/" + name + ".out"); }

  // rfdi ARGS (not a run: sim, mcap-info); its exit status, its output in dir_/NAME.out.
  int rfdi(const std::vector<std::string>& args, const std::string& name) {
    return wait_for(start(with({rfdi_bin()}, args), dir_ + "/" + name + ".out"), 120s);
  }

  void record_sim(const std::string& stem) {
    ASSERT_EQ(rfdi(with({"sim", "--report", dir_ + "/" + stem + ".json", "--trace",
                         dir_ + "/" + stem + ".csv", "--record", dir_ + "/" + stem + ".mcap"},
                        kScenario),
                   stem),
              0)
        << out(stem);
  }

  // Copies the first `n` bytes of `from` to `to` (a recording cut off there).
  void cut(const std::string& from, const std::string& to, uint64_t n) {
    const std::string bytes = slurp(from);
    ASSERT_LE(n, bytes.size());
    std::ofstream(to, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(n));
  }

  // `rfdi mcap-info` of a cut recording says it is cut (status 1) and where; the reader, reading
  // as far as it can, finds what rfdi says it holds.
  void expect_read_to_the_cut(const std::string& path, const std::string& where) {
    EXPECT_EQ(rfdi({"mcap-info", path}, "info"), 1) << out("info");
    EXPECT_NE(out("info").find(where), std::string::npos) << where << " not in:\n" << out("info");
    ASSERT_EQ(rfdi({"mcap-info", "--json", path}, "info_json"), 1);
    std::ofstream(dir_ + "/info.json") << out("info_json");
    EXPECT_EQ(reader({"--mcap", path, "--truncated", "--info", dir_ + "/info.json"}, "cut"), 0)
        << out("cut");
  }
};

TEST_F(Recording, SimRecordingIsReadByAnIndependentReaderAsTheReportAndTraceSay) {
  record_sim("sim");
  EXPECT_EQ(reader({"--mcap", dir_ + "/sim.mcap", "--steps", std::to_string(kSteps), "--report",
                    dir_ + "/sim.json", "--trace", dir_ + "/sim.csv", "--expect-events"},
                   "check"),
            0)
      << out("check");
  EXPECT_EQ(rfdi({"mcap-info", dir_ + "/sim.mcap"}, "info"), 0) << out("info");
  EXPECT_NE(out("info").find("complete: "), std::string::npos) << out("info");
  EXPECT_NE(out("info").find("last plant state: step 3999"), std::string::npos) << out("info");
}

// The services publish, and the recorder records, exactly what rfdi sim computes: every
// deterministic channel byte for byte; the heartbeats besides.
TEST_F(Recording, LockstepRunRecordingIsTheSimulationsByteForByte) {
  record_sim("sim");
  const pid_t run =
      start_run(with(kScenario, {"--trace", dir_ + "/run.csv", "--record", dir_ + "/run.mcap"}),
                dir_ + "/run.json");
  ASSERT_EQ(wait_for(run, 300s), 0) << slurp(dir_ + "/run.out");
  EXPECT_EQ(reader({"--mcap", dir_ + "/run.mcap", "--steps", std::to_string(kSteps), "--report",
                    dir_ + "/run.json", "--trace", dir_ + "/run.csv", "--same-as",
                    dir_ + "/sim.mcap", "--expect-health", "--expect-events"},
                   "check"),
            0)
      << out("check");
  const std::string log = slurp(dir_ + "/recorder.log");
  EXPECT_NE(log.find("chunk write"), std::string::npos) << "the recorder logs its figures";
}

// Realtime: the recorder keeps up at 1 kHz (every state recorded), and what it recorded is what it
// reported (whatever a loaded machine made of the run: the events are not checked for). Replayed
// with its own settings, the recording gives the live run's residuals, signatures and report:
// the services' outputs depend on the samples they took, not on when they came. A run in which a
// service dropped or missed a sample is replayed as recorded, and the replay must say so.
TEST_F(Recording, RealtimeRunRecordsEveryStepAndReplaysToItsLiveReport) {
  const pid_t run = start_run(
      with(kScenario, {"--mode", "realtime", "--record", dir_ + "/rt.mcap"}), dir_ + "/rt.json");
  ASSERT_EQ(wait_for(run, 120s), 0) << slurp(dir_ + "/run.out");
  EXPECT_EQ(reader({"--mcap", dir_ + "/rt.mcap", "--steps", std::to_string(kSteps), "--report",
                    dir_ + "/rt.json", "--expect-health"},
                   "check"),
            0)
      << out("check");

  ASSERT_EQ(rfdi({"replay", dir_ + "/rt.mcap", "--report", dir_ + "/replay.json"}, "replay"), 0)
      << out("replay");
  const Json live = Json::parse(slurp(dir_ + "/rt.json"));
  const Json replayed = Json::parse(slurp(dir_ + "/replay.json"));
  const Json& r = replayed["replay"];
  EXPECT_EQ(r["recorded_mode"], "realtime");
  EXPECT_EQ(r["steps_replayed"], kSteps) << r.dump();
  EXPECT_EQ(r["residuals_equal"]["compared"], kSteps) << r.dump();
  EXPECT_EQ(r["signatures_equal"]["compared"], kSteps) << r.dump();
  int64_t dropped = 0;
  for (const auto& [service, n] : live["timing"]["inputs_dropped"].items()) dropped += n.get<int64_t>();
  const int64_t gaps = live["timing"]["steps_lost"].get<int64_t>() + live["timing"]["steps_filled_in"].get<int64_t>();
  if (dropped == 0 && gaps == 0) {
    EXPECT_EQ(r["residuals_equal"]["equal"], kSteps) << r.dump();
    EXPECT_EQ(r["signatures_equal"]["equal"], kSteps) << r.dump();
    EXPECT_TRUE(r["matches_recorded_report"].get<bool>()) << out("replay");
    EXPECT_NE(out("replay").find("the report equals the recording's report.json"), std::string::npos)
        << out("replay");
    const Json a = without_run_fields(live);
    Json b = without_run_fields(replayed);
    b.erase("replay");
    EXPECT_EQ(a, b) << first_difference(a, b);
  } else {
    // The live services saw less than the recording holds: the two need not agree, and this run
    // shows nothing about it either way.
    GTEST_SKIP() << "the realtime run dropped " << dropped << " samples and had " << gaps
                 << " steps with gaps: its replay is not compared with its report";
  }
}

// Cut in the middle of chunk 3 (of 1 s of simulated time each), in the middle of chunk 2's
// message indexes, and before any chunk: read up to the last whole chunk.
TEST_F(Recording, ACutRecordingIsReadUpToItsLastWholeChunk) {
  record_sim("sim");
  const mcap::Scan whole = mcap::scan_file(dir_ + "/sim.mcap");
  ASSERT_TRUE(whole.complete);
  ASSERT_EQ(whole.chunks.size(), 4u);  // [0, 1) s, [1, 2) s, ...
  const mcap::ChunkInfo& third = whole.chunks[2];
  cut(dir_ + "/sim.mcap", dir_ + "/a.mcap", third.offset + third.length / 2);
  expect_read_to_the_cut(dir_ + "/a.mcap", "truncated after chunk 2 at t = 1.999 s");
  // Between chunk 2 and its message indexes' end: chunk 2 is whole.
  cut(dir_ + "/sim.mcap", dir_ + "/b.mcap", third.offset - 5);
  expect_read_to_the_cut(dir_ + "/b.mcap", "truncated after chunk 2 at t = 1.999 s");
  // Before the first chunk: the channels and the configuration, no messages.
  cut(dir_ + "/sim.mcap", dir_ + "/c.mcap", whole.chunks[0].offset + 100);
  EXPECT_EQ(rfdi({"mcap-info", dir_ + "/c.mcap"}, "info"), 1);
  EXPECT_NE(out("info").find("truncated before its first whole chunk"), std::string::npos)
      << out("info");
  EXPECT_NE(out("info").find("config.pbtxt"), std::string::npos) << out("info");
}

// The recorder killed (SIGKILL) during a lockstep run: the recording it leaves reads up to its
// last whole chunk, the configuration included, and rfdi says where it stops.
TEST_F(Recording, AKilledRecorderLeavesARecordingReadUpToItsLastWholeChunk) {
  const std::string path = dir_ + "/killed.mcap";
  const pid_t run =
      start_run({"--config", "deploy/scenarios/paper_free_swinging.pbtxt", "--fault",
                 "joint=1,type=free_swinging,onset=2", "--duration", "30", "--record", path},
                dir_ + "/killed.json");
  // Until three chunks are whole in the file (each is written whole, then the next begins).
  size_t chunks = 0;
  for (const auto until = std::chrono::steady_clock::now() + 120s;
       chunks < 3 && std::chrono::steady_clock::now() < until;) {
    std::this_thread::sleep_for(200ms);
    struct stat st {};
    if (stat(path.c_str(), &st) == 0 && st.st_size > 0)
      chunks = mcap::scan_file(path).chunks.size();
  }
  ASSERT_GE(chunks, 3u) << slurp(dir_ + "/run.out");
  ASSERT_EQ(kill(services().at("recorder"), SIGKILL), 0);
  EXPECT_EQ(wait_for(run, 60s), 1) << slurp(dir_ + "/run.out");
  EXPECT_NE(slurp(dir_ + "/run.out").find("rfdi-recorder"), std::string::npos);
  const mcap::Scan s = mcap::scan_file(path);
  EXPECT_FALSE(s.complete);
  EXPECT_TRUE(s.problems.empty()) << s.problems.front();
  ASSERT_GE(s.chunks.size(), 3u);
  ASSERT_FALSE(s.attachments.empty());
  EXPECT_EQ(s.attachments[0].name, "config.pbtxt");
  expect_read_to_the_cut(path,
                         "truncated after chunk " + std::to_string(s.chunks.size()) + " at t = ");
}

// Bad outputs are bad input: nothing runs.
TEST_F(Recording, ARecordingThatCannotBeWrittenIsRefusedBeforeAnythingRuns) {
  EXPECT_EQ(rfdi({"sim", "--duration", "0.1", "--record", dir_ + "/no/such/dir/x.mcap"}, "bad"), 2);
  EXPECT_NE(out("bad").find("recording " + dir_ + "/no/such/dir/x.mcap"), std::string::npos)
      << out("bad");
  EXPECT_EQ(rfdi({"sim", "--duration", "0.1", "--record", dir_}, "dir"), 2);
  EXPECT_NE(out("dir").find("is a directory"), std::string::npos) << out("dir");
  const std::string same = dir_ + "/same";
  EXPECT_EQ(rfdi({"sim", "--duration", "0.1", "--report", same, "--record", same}, "same"), 2);
  EXPECT_NE(out("same").find("are the same file"), std::string::npos) << out("same");
  const pid_t run =
      start_run({"--duration", "0.1", "--record", dir_ + "/no/such/dir/x.mcap"}, dir_ + "/r.json");
  EXPECT_EQ(wait_for(run, 30s), 2);
  EXPECT_NE(slurp(dir_ + "/run.out").find("recording "), std::string::npos)
      << slurp(dir_ + "/run.out");
  EXPECT_TRUE(services().empty()) << "a service was started";
  std::ofstream(dir_ + "/junk.mcap") << "not a recording\n";
  EXPECT_EQ(rfdi({"mcap-info", dir_ + "/junk.mcap"}, "junk"), 2);
  EXPECT_NE(out("junk").find("not an MCAP file"), std::string::npos) << out("junk");
}

}  // namespace
