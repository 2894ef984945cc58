#include "services/rfdi/replay.h"

#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>

#include "common/config/config.h"
#include "common/record/recording.h"
#include "common/report/output.h"
#include "common/report/report.h"
#include "common/report/trace.h"

namespace rfdi {
namespace {

namespace pb = google::protobuf;

bool same_value(const pb::Message& a, const pb::Message& b, const pb::FieldDescriptor* f, int i) {
  const pb::Reflection* ra = a.GetReflection();
  const pb::Reflection* rb = b.GetReflection();
  const bool rep = f->is_repeated();
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
      return rep ? ra->GetRepeatedInt32(a, f, i) == rb->GetRepeatedInt32(b, f, i)
                 : ra->GetInt32(a, f) == rb->GetInt32(b, f);
    case pb::FieldDescriptor::CPPTYPE_INT64:
      return rep ? ra->GetRepeatedInt64(a, f, i) == rb->GetRepeatedInt64(b, f, i)
                 : ra->GetInt64(a, f) == rb->GetInt64(b, f);
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      return rep ? ra->GetRepeatedUInt32(a, f, i) == rb->GetRepeatedUInt32(b, f, i)
                 : ra->GetUInt32(a, f) == rb->GetUInt32(b, f);
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return rep ? ra->GetRepeatedUInt64(a, f, i) == rb->GetRepeatedUInt64(b, f, i)
                 : ra->GetUInt64(a, f) == rb->GetUInt64(b, f);
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      return rep ? ra->GetRepeatedDouble(a, f, i) == rb->GetRepeatedDouble(b, f, i)
                 : ra->GetDouble(a, f) == rb->GetDouble(b, f);
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      return rep ? ra->GetRepeatedFloat(a, f, i) == rb->GetRepeatedFloat(b, f, i)
                 : ra->GetFloat(a, f) == rb->GetFloat(b, f);
    case pb::FieldDescriptor::CPPTYPE_BOOL:
      return rep ? ra->GetRepeatedBool(a, f, i) == rb->GetRepeatedBool(b, f, i)
                 : ra->GetBool(a, f) == rb->GetBool(b, f);
    case pb::FieldDescriptor::CPPTYPE_ENUM:
      return rep ? ra->GetRepeatedEnumValue(a, f, i) == rb->GetRepeatedEnumValue(b, f, i)
                 : ra->GetEnumValue(a, f) == rb->GetEnumValue(b, f);
    case pb::FieldDescriptor::CPPTYPE_STRING:
      return rep ? ra->GetRepeatedString(a, f, i) == rb->GetRepeatedString(b, f, i)
                 : ra->GetString(a, f) == rb->GetString(b, f);
    case pb::FieldDescriptor::CPPTYPE_MESSAGE:
      return rep ? ra->GetRepeatedMessage(a, f, i).SerializeAsString() ==
                       rb->GetRepeatedMessage(b, f, i).SerializeAsString()
                 : ra->GetMessage(a, f).SerializeAsString() ==
                       rb->GetMessage(b, f).SerializeAsString();
  }
  return false;
}

void diff(const pb::Message& a, const pb::Message& b, const std::string& prefix,
          std::vector<std::string>& out) {
  const pb::Descriptor* d = a.GetDescriptor();
  const pb::Reflection* ra = a.GetReflection();
  const pb::Reflection* rb = b.GetReflection();
  for (int j = 0; j < d->field_count(); ++j) {
    const pb::FieldDescriptor* f = d->field(j);
    const std::string path = prefix.empty() ? f->name() : prefix + "." + f->name();
    if (f->is_repeated()) {
      const int n = ra->FieldSize(a, f);
      bool same = n == rb->FieldSize(b, f);
      for (int i = 0; same && i < n; ++i) same = same_value(a, b, f, i);
      if (!same) out.push_back(path);
    } else if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      diff(ra->GetMessage(a, f), rb->GetMessage(b, f), path, out);
    } else if (!same_value(a, b, f, 0)) {
      out.push_back(path);
    }
  }
}

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

// Two names for one file (the report would replace the recording it reads).
bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  return !a.empty() && !b.empty() && stat(a.c_str(), &sa) == 0 && stat(b.c_str(), &sb) == 0 &&
         sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

// The report without what differs between runs of the same steps: "timing", and the replay's own
// section.
Json comparable(Json r) {
  r.erase("timing");
  r.erase("replay");
  return r;
}

// The top-level keys whose values differ.
std::vector<std::string> differing_keys(const Json& a, const Json& b) {
  std::vector<std::string> keys;
  for (const auto& [key, value] : a.items()) {
    if (!b.contains(key) || b[key] != value) keys.push_back(key);
  }
  for (const auto& [key, value] : b.items()) {
    if (!a.contains(key)) keys.push_back(key);
  }
  return keys;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

Json step_or_null(int64_t k) { return k >= 0 ? Json(k) : Json(nullptr); }

Json divergence_json(const Divergence& d, double dt) {
  if (d.command == 0 && d.in_force_step < 0) return nullptr;
  Json j;
  j["command"] = d.command > 0 ? Json(d.command) : Json(nullptr);
  j["recorded"] = d.recorded_decided >= 0 ? Json{{"decided_step", d.recorded_decided},
                                                {"effective_step", d.recorded_effective}}
                                          : Json(nullptr);
  j["replayed"] = d.replayed_decided >= 0 ? Json{{"decided_step", d.replayed_decided},
                                                {"effective_step", d.replayed_effective}}
                                          : Json(nullptr);
  j["in_force_step"] = step_or_null(d.in_force_step);
  j["from_step"] = step_or_null(d.from_step);
  j["from_t_s"] = d.from_step >= 0 ? Json(d.from_step * dt) : Json(nullptr);
  j["steps_after"] = d.steps;
  return j;
}

// What the divergence means, for stderr.
std::string divergence_text(const Divergence& d, double dt, int64_t replayed) {
  std::string s;
  if (d.command > 0) {
    s = "command " + std::to_string(d.command) + " differs (recorded: " +
        (d.recorded_decided >= 0 ? "decided at step " + std::to_string(d.recorded_decided) +
                                       ", in force from " + std::to_string(d.recorded_effective)
                                 : std::string("none")) +
        "; replayed: " +
        (d.replayed_decided >= 0 ? "decided at step " + std::to_string(d.replayed_decided) +
                                       ", in force from " + std::to_string(d.replayed_effective)
                                 : std::string("none")) +
        ")";
  }
  if (d.in_force_step >= 0) {
    s += std::string(s.empty() ? "" : "; ") + "the recorded controller's joint actions or stop " +
         "differ from the replay's from step " + std::to_string(d.in_force_step);
  }
  if (d.diverged()) {
    s += ". From step " + std::to_string(d.from_step) + " (t = " + fmt("%.3f", d.from_step * dt) +
         " s) on, " + std::to_string(d.steps) + " of the " + std::to_string(replayed) +
         " replayed steps measure an arm that followed the recorded run's decisions, not the "
         "replay's: the report's figures from there on are not what these settings would have "
         "done";
  } else {
    s += ", but only after the last replayed step: no measurement depends on it";
  }
  return s;
}

// A replay of a whole recording: the replay itself (what it compared), what was read, where the
// commands part, and the report as rfdi sim writes it.
struct ReplayRun {
  std::unique_ptr<Replay> replay;
  record::StepsRead read;
  Divergence divergence;
  Json report;
};

// Replays `file` (read as `in` says) with `p`, each step to `trace` if given.
ReplayRun replay_steps(const std::string& file, const record::RecordingInfo& in,
                       const SystemParams& p, const std::string& mode, TraceWriter* trace) {
  ReplayRun run;
  run.replay = std::make_unique<Replay>(p);
  Replay& replay = *run.replay;
  std::array<FaultClass, kMaxJoints> classes{};
  const auto t0 = std::chrono::steady_clock::now();
  run.read = record::read_steps(
      file, p, in.scan.complete, [&](const FaultSpec& x) { replay.add_fault(x); },
      [&](const RecordedStep& r) {
        const ReplayStepView v = replay.step(r);
        if (trace) {
          for (int i = 0; i < r.sample.q.size(); ++i) classes[i] = v.supervisor.current_class(i);
          trace->write({r.sample, r.truth, r.cmd, v.detection, v.signature, classes.data()});
        }
      });
  // Acknowledgements change only the alerts' flag: applied once every alert is raised.
  for (const uint64_t id : run.read.acks) (void)replay.acknowledge(id);
  run.divergence = replay.divergence(run.read.commands);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int64_t steps = replay.last_step() + 1;
  const Estimators& est = replay.estimators();
  run.report = make_report(p, mode, steps, replay.evaluator(), est.supervisor().record(),
                           est.identifier().method(), {wall, steps * p.dt, {}});
  return run;
}

}  // namespace

Json replayed_report(const std::string& file) {
  const record::RecordingInfo in = record::read_info(file);
  if (!in.rfdi) throw ConfigError(file + ": not an rfdi recording (its channels are not rfdi's topics)");
  const ReplayConfig rc = replay_config(in, {}, {}, "replay");
  return replay_steps(file, in, rc.p, in.value("mode").empty() ? "replay" : in.value("mode"), nullptr).report;
}

std::vector<std::string> differing_fields(const config::Config& a, const config::Config& b) {
  std::vector<std::string> out;
  diff(a, b, "", out);
  return out;
}

bool replay_may_change(const std::string& path) {
  for (const char* p : {"detector", "identifier", "supervisor", "dds", "realtime", "run.mode"}) {
    const std::string prefix = p;
    if (path == prefix || path.rfind(prefix + ".", 0) == 0) return true;
  }
  return false;
}

ReplayConfig replay_config(const record::RecordingInfo& in, const std::vector<std::string>& configs,
                           const std::vector<std::string>& sets, const std::string& who) {
  if (!in.has_config) {
    throw ConfigError(in.path + ": no configuration in it (attachment config.pbtxt)" +
                      (in.scan.complete ? "" : ": the file is cut off before it"));
  }
  const std::string origin = in.path + ":config.pbtxt";
  ConfigBuilder recorded;
  recorded.add_text(in.config_text, origin);
  ConfigBuilder b;
  b.add_text(in.config_text, origin);
  for (const auto& c : configs) b.add_file(c);
  for (const auto& s : sets) b.set(s);
  ReplayConfig rc;
  rc.recorded = recorded.config();
  rc.merged = b.config();
  rc.changed = differing_fields(rc.recorded, rc.merged);
  std::string fixed;
  for (const auto& path : rc.changed) {
    if (replay_may_change(path)) continue;
    // A list of messages (faults) is recorded by its entries.
    std::string where = b.origin(path);
    if (where.empty()) where = b.origin(path + "[0]");
    fixed += "\n  " + path + " (set by " + (where.empty() ? "a layer" : where) + ")";
  }
  if (!fixed.empty()) {
    throw ConfigError(who + ": cannot change in replay (the run, robot, plant with its sensors "
                      "and noise, faults and controller made the recorded measurements; only "
                      "detector, identifier and supervisor settings replay differently):" + fixed);
  }
  rc.p = b.build();
  return rc;
}

CLI::App* add_replay_command(CLI::App& app, ReplayFlags& f) {
  auto* c = app.add_subcommand(
      "replay", "Run the detector, identifier and supervisor offline over a recording "
                "(--record), with other settings if given, and write the report");
  c->add_option("file", f.file, "The recording (MCAP)")->required();
  c->add_option("--config", f.configs,
                "Configuration layered over the recording's (repeatable; detector, identifier "
                "and supervisor settings only)")
      ->check(CLI::ExistingFile);
  c->add_option("--set", f.sets, "Override one estimator setting: PATH=VALUE (repeatable)");
  c->add_option("--report", f.report, "Write the JSON report here (default: stdout)");
  c->add_option("--trace", f.trace, "Write every replayed step as CSV here");
  return c;
}

int replay_recording(const ReplayFlags& f) {
  const char* who = "rfdi replay";
  record::RecordingInfo in;
  ReplayConfig rc;
  try {
    in = record::read_info(f.file);
    if (!in.rfdi) {
      std::cerr << who << ": " << f.file << ": not an rfdi recording (its channels are not "
                << "rfdi's topics)\n";
      return 2;
    }
    rc = replay_config(in, f.configs, f.sets, who);
  } catch (const mcap::McapError& e) {
    std::cerr << who << ": " << e.what() << "\n";
    return 2;
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    std::cerr << (what.rfind(who, 0) == 0 ? "" : std::string(who) + ": ") << what
              << (what.empty() || what.back() != '\n' ? "\n" : "");
    return 2;
  }
  if (const std::string why = check_output_paths(f.report, f.trace); !why.empty()) {
    std::cerr << who << ": " << why << "\n";
    return 2;
  }
  for (const auto* out : {&f.report, &f.trace}) {
    if (same_file(*out, f.file)) {
      std::cerr << who << ": " << *out << " is the recording being replayed\n";
      return 2;
    }
  }
  const SystemParams& p = rc.p;
  const std::string mode = in.value("mode").empty() ? "replay" : in.value("mode");
  const bool own = rc.changed.empty();
  try {
    std::unique_ptr<TraceWriter> trace;
    if (!f.trace.empty()) trace = std::make_unique<TraceWriter>(f.trace, p.plant.q0.size());
    const ReplayRun run = replay_steps(f.file, in, p, mode, trace.get());
    if (trace) trace->finish();
    const Replay& replay = *run.replay;
    const record::StepsRead& read = run.read;
    const Divergence& div = run.divergence;
    Json report = run.report;

    // The recorded report, compared where the replay must give it.
    std::vector<std::string> report_diff;
    bool compared = false;
    if (own && in.scan.complete && in.has_report) {
      try {
        report_diff = differing_keys(comparable(Json::parse(in.report_json)), comparable(report));
        compared = true;
      } catch (const std::exception& e) {
        std::cerr << who << ": " << f.file << ": its report.json does not parse: " << e.what() << "\n";
      }
    }
    const OutputMatch& m = replay.outputs();
    Json r;
    r["recording"] = f.file;
    r["recorded_mode"] = mode;
    r["rfdi_commit"] = in.value("rfdi_commit");
    r["settings"] = own ? "recorded" : "changed";
    r["changed_fields"] = rc.changed;
    r["complete_recording"] = in.scan.complete;
    r["stopped"] = in.scan.stopped;
    r["steps_in_run"] = p.steps;
    r["steps_replayed"] = replay.steps_replayed();
    r["steps_cut_off"] = read.cut_off;
    r["steps_filled_in"] = read.filled_in;
    r["steps_lost"] = read.lost;
    r["samples_rejected"] = read.rejected;
    r["samples_repeated"] = read.duplicates;
    r["samples_late"] = read.late;
    r["injected_faults"] = read.injected.size();
    r["residuals_equal"] = {{"compared", m.residuals}, {"equal", m.residuals_equal}};
    r["signatures_equal"] = {{"compared", m.signatures}, {"equal", m.signatures_equal}};
    r["responses_applied"] = {{"recorded", rc.recorded.supervisor().apply_responses()},
                              {"replayed", p.supervisor.apply_responses}};
    r["divergence"] = divergence_json(div, p.dt);
    r["matches_recorded_report"] = compared ? Json(report_diff.empty()) : Json(nullptr);
    report["replay"] = r;

    // What was replayed, on stderr.
    std::fprintf(stderr, "%s: %s (%s, %lld steps): replayed %lld steps with %s\n", who,
                 f.file.c_str(), mode.c_str(), static_cast<long long>(p.steps),
                 static_cast<long long>(replay.steps_replayed()),
                 own ? "the recording's own settings"
                     : ("changed settings: " + joined(rc.changed)).c_str());
    if (!in.scan.complete) {
      std::fprintf(stderr,
                   "%s: the recording is cut off after chunk %zu (%s): replayed up to step %lld "
                   "(t = %.3f s), %lld steps after it incomplete; the report covers only the "
                   "steps replayed\n",
                   who, in.scan.chunks.size(), in.scan.stopped.c_str(),
                   static_cast<long long>(replay.last_step()),
                   replay.last_step() * p.dt, static_cast<long long>(read.cut_off));
    }
    if (read.filled_in + read.lost + read.rejected + read.duplicates + read.late > 0) {
      std::fprintf(stderr,
                   "%s: %lld steps with a stream missing (the one before standing in), %lld "
                   "steps without a state, %lld samples rejected, %lld repeated, %lld late\n",
                   who, static_cast<long long>(read.filled_in), static_cast<long long>(read.lost),
                   static_cast<long long>(read.rejected), static_cast<long long>(read.duplicates),
                   static_cast<long long>(read.late));
    }
    if (m.residuals > 0) {
      std::fprintf(stderr, "%s: residuals equal to the recorded ones at %lld of %lld steps, "
                   "signatures at %lld of %lld\n", who, static_cast<long long>(m.residuals_equal),
                   static_cast<long long>(m.residuals), static_cast<long long>(m.signatures_equal),
                   static_cast<long long>(m.signatures));
    }
    if (div.command > 0 || div.in_force_step >= 0) {
      std::fprintf(stderr, "%s: %s: %s\n", who, div.diverged() ? "WARNING" : "note",
                   divergence_text(div, p.dt, replay.steps_replayed()).c_str());
    }
    bool failed = false;
    if (compared) {
      if (report_diff.empty()) {
        std::fprintf(stderr, "%s: the report equals the recording's report.json but for "
                     "\"timing\" (and this \"replay\" section)\n", who);
      } else {
        std::fprintf(stderr, "%s: the report differs from the recording's report.json in: %s\n",
                     who, joined(report_diff).c_str());
        // sim and lockstep runs are deterministic: their own settings must give their report.
        failed = mode == "sim" || mode == "lockstep";
      }
    }
    const std::string text = report.dump(2) + "\n";
    if (!f.report.empty()) {
      write_file_atomically(f.report, text);
    } else {
      std::cout << text;
    }
    return failed ? 1 : 0;
  } catch (const ConfigError& e) {
    std::cerr << who << ": " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << who << ": " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << who << ": " << e.what() << "\n";
    return 1;
  }
}

}  // namespace rfdi
