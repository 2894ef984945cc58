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

}  // namespace rfdi
