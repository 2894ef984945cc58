// Seeing a running system from the command line, with the habits of the ROS 2 CLI:
//   rfdi topics   every topic seen in discovery: its type, its writers and readers by service
//                 (any participant: rfdi's, or another tool's, named by its participant name),
//                 and the QoS they announce;
//   rfdi echo T   the samples of topic T, as text or one JSON object per line;
//   rfdi top      every service from its heartbeats: alive, rate, last step, rejected and
//                 undecodable samples, deadline misses, CPU and memory, refreshed in place.
// Each takes --domain and --profile (and --secure/--identity) and says which it used when
// nothing answers.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "services/rfdi/console.h"

namespace rfdi {

struct InspectFlags {
  ConsoleFlags console;  // domain, profile, wait_s (discovery), security
  std::string topic;     // echo
  int count = 0;         // echo: samples; top: refreshes (0: until stopped)
  bool json = false;     // echo, topics: JSON lines
  double interval_s = 1.0;  // top
};

struct InspectCommands {
  CLI::App* topics = nullptr;
  CLI::App* echo = nullptr;
  CLI::App* top = nullptr;
};

// Adds the three subcommands and their flags to `app`.
InspectCommands add_inspect_commands(CLI::App& app, InspectFlags& f);

// Exit status: 0 done, 1 nothing answered (no participant, no sample, no heartbeat within the
// wait) or a DDS failure, 2 bad input (an unknown topic, unreadable credentials).
int list_topics(const InspectFlags& f);
int echo_topic(const InspectFlags& f);
int show_top(const InspectFlags& f);

}  // namespace rfdi
