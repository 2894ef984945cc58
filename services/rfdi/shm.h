// Fast DDS shared-memory files in /dev/shm, and removing the ones a run left behind:
//   fastrtps_<id> segments and fastrtps_port<N> ports, each with a lock file (<name>_el or _sl)
//     that its live users hold (the test `fastdds shm clean` uses); Fast DDS leaves port files
//     (and their sem.*_mutex) behind even on a clean exit, and a killed process leaves its
//     segments;
//   fast_datasharing_<writer GUID> segments of data-sharing writers, whose GUID prefix holds the
//     writer process's pid (bytes 4-5, little-endian).
#pragma once

#include <set>
#include <string>
#include <sys/types.h>

namespace rfdi {

// Names (not paths) of the Fast DDS files in /dev/shm.
[[nodiscard]] std::set<std::string> fastdds_shm_files();

// Removes, among `created` (files that appeared during a run on `domain` whose processes, `pids`,
// have all exited): unlocked segments and ports, ports of `domain` with no lock file, their
// mutexes, and data-sharing segments of `pids`. Returns the names of `created` still present.
std::set<std::string> remove_run_shm(const std::set<std::string>& created, int domain,
                                     const std::set<pid_t>& pids);

}  // namespace rfdi
