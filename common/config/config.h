// Loads, layers and validates the configuration (README "Configuration").
//
// Layers, later wins: the built-in deploy/config/defaults.pbtxt, each --config file in order, then
// each override (--set PATH=VALUE, --model-mismatch, --noise-scale, ...). A repeated field set by
// a later layer replaces the earlier list. Every field remembers where its value came from, so an
// error names the file and line (or the flag) that set the wrong value, the field, and what was
// expected. Nothing here runs a simulation; build() turns a valid Config into SystemParams.
//
// All errors are ConfigError (the command line maps them to exit status 2).
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <google/protobuf/text_format.h>

#include "common/config/rfdi_config.pb.h"
#include "common/config/system_params.h"

namespace rfdi {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ConfigBuilder {
 public:
  // Starts from the built-in defaults.
  ConfigBuilder();

  // Layers a text-format file. Throws ConfigError "FILE:LINE:COL: what" on unreadable or
  // malformed files and unknown fields or enum values.
  void add_file(const std::string& path);
  // Layers text-format `text` as if read from a file named `origin`.
  void add_text(const std::string& text, const std::string& origin);
  // "dotted.path=value"; a repeated scalar takes "v1,v2,...". Throws ConfigError naming the flag.
  void set(const std::string& assignment, const std::string& flag = "--set");
  // --fault SPEC: "joint=1,type=ramp,onset=30[,slope=0.048][,tau_max=0.838]". The faults of all
  // add_fault calls together replace the faults of the files.
  void add_fault(const std::string& spec);
  // --model-mismatch NAME=FACTOR, NAME one of p1 p2 p3 fd1 fd2 fs1 fs2.
  void add_mismatch(const std::string& assignment);

  // The layered configuration (command-line faults applied).
  [[nodiscard]] config::Config config() const;
  // Where the value of `path` (e.g. "detector.mu") came from, or "" if nowhere.
  [[nodiscard]] std::string origin(const std::string& path) const;

  // Validates every field and produces the parameters. Throws ConfigError listing every problem.
  [[nodiscard]] SystemParams build() const;

 private:
  void layer(const config::Config& overlay, const std::string& origin,
             const google::protobuf::TextFormat::ParseInfoTree* tree);

  config::Config cfg_;
  std::map<std::string, std::string> origin_;
  std::vector<config::FaultConfig> cli_faults_;
  std::vector<std::string> cli_fault_specs_;
};

// The built-in defaults text (deploy/config/defaults.pbtxt), compiled in.
extern const char* const kDefaultsText;

// The configured defaults as parameters: ConfigBuilder().build(). The parameter structs hold no
// defaults of their own (their members are NaN, -1 or empty until set), so tests and benchmarks
// take theirs from here, and there is one copy of every default: deploy/config/defaults.pbtxt.
[[nodiscard]] SystemParams default_params();

// The members of `p` a build left unset (NaN, a negative count, a per-joint vector of the wrong
// size), as "plant.dt, detector.mu"; "" if none. build() throws std::logic_error unless it is "".
[[nodiscard]] std::string unset_params(const SystemParams& p);

// Limits of a run that no single field states (README "Configuration"), with their reasons.
// Steps of one run: 1e9 is 11.6 days at 1 kHz, or 37 minutes of the core's ~450,000 steps/s.
inline constexpr double kMaxSteps = 1e9;
// Samples in the classifier's window (max_window_s / (dt_s decimation)): every evaluation goes
// over the whole window (and sorts it for the saturation fit), once per classify period.
inline constexpr double kMaxWindowSamples = 1e5;
// What a run may allocate for what the configuration sizes (estimated_run_bytes()); at most this
// and a quarter of the machine's memory, so that the six services of a run fit on one host.
inline constexpr double kMaxRunBytes = 1024.0 * 1024 * 1024;
// A configuration file or text: a few kilobytes; a megabyte is no configuration.
inline constexpr size_t kMaxConfigBytes = 1 << 20;
// A string field without a max_length of its own in the schema.
inline constexpr size_t kMaxStringBytes = 4096;

// Bytes the run's configuration makes the core allocate (the classifier's window of every joint
// and its workspace; everything else is fixed or per event).
[[nodiscard]] double estimated_run_bytes(const SystemParams& p);

// True if `s` is valid UTF-8 (no overlong forms, no surrogates, nothing above U+10FFFF).
[[nodiscard]] bool valid_utf8(const std::string& s);
// `s` as an error message may quote it: control characters, and every byte of text that is not
// valid UTF-8, written as \xNN.
[[nodiscard]] std::string printable(const std::string& s);

// The configuration's enums as the core's, by explicit tables; UNSPECIFIED (or a value the table
// lacks) throws ConfigError. Each table covers every value of its enum (tests/unit/config_test.cc).
[[nodiscard]] FaultType core_fault_type(config::FaultType t);
[[nodiscard]] FaultClass core_fault_class(config::FaultClass c);
[[nodiscard]] Action core_action(config::Action a);
[[nodiscard]] Severity core_severity(config::Severity s);
[[nodiscard]] IdentifierMethod core_identifier_method(config::IdentifierMethod m);
[[nodiscard]] PlantIntegrator core_plant_integrator(config::PlantIntegrator m);
// true: the observer runs from the first sample (ALWAYS); false: from the detection.
[[nodiscard]] bool core_identifier_always_on(config::IdentifierStart s);

}  // namespace rfdi
