// What the command-line tests share: running the rfdi binary under test (RFDI_BIN, else
// build/rfdi) through the shell, its status and everything it printed; reading a file whole.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace rfdi::clitest {

struct Result {
  int status;  // the exit status; -1 if it did not exit
  std::string output;  // stdout and stderr
};

// rfdi ARGS, with `env` (e.g. "PATH=/nowhere") before it on the shell's command line.
inline Result rfdi(const std::string& args, const std::string& env = "") {
  const char* bin = std::getenv("RFDI_BIN");
  const std::string cmd = env + " " + std::string(bin ? bin : "build/rfdi") + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace rfdi::clitest
