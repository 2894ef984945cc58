// `rfdi console`: the operator's console in a browser. An HTTP server (cpp-httplib) on
// localhost serves one page and pushes the running system to it as server-sent events: every
// service's health, the joints' positions and residuals with their thresholds, the diagnoses
// with their candidates, the response in force and the alerts. The page's Acknowledge button
// posts to /ack, which sends the same acknowledgement as `rfdi ack`; the supervisor's
// confirmation comes back as the alert's update.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "services/rfdi/console.h"

namespace rfdi {

struct WebConsoleFlags {
  ConsoleFlags console;
  int port = 8080;
  std::string bind = "127.0.0.1";
  double lost_after_s = 0.5;  // a service silent this long is shown lost
};

CLI::App* add_web_console_command(CLI::App& app, WebConsoleFlags& f);
// Serves until SIGINT or SIGTERM. Exit status: 0, 1 if the port cannot be bound or DDS fails,
// 2 on bad credentials.
int serve_web_console(const WebConsoleFlags& f);

}  // namespace rfdi
