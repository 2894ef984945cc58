// `rfdi summary REPORT...`: one table row per report (detection delays, identification error,
// final class per joint, false alarms).
#pragma once
#include <string>
#include <vector>

namespace rfdi {
// Prints the table to stdout; returns 0, or 2 naming a report that cannot be read.
int print_summary(const std::vector<std::string>& reports);
}  // namespace rfdi
