#pragma once
// The built executables and a shell runner for the trolley-sim -> trolley-process end-to-end
// tests (tests/integration/process, tests/integration/geoid). The tests run from the repository
// root; TROLLEY_BUILD_DIR names the build directory.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace trolley::test {

inline std::string build_dir() {
  const char* b = std::getenv("TROLLEY_BUILD_DIR");
  return b ? b : "build";
}
inline std::string sim() { return build_dir() + "/tools/trolley-sim/trolley-sim"; }
inline std::string proc() { return build_dir() + "/processing/trolley-process/trolley-process"; }

struct Result {
  int code;         ///< exit code, -1 when killed by a signal
  std::string out;  ///< stdout and stderr together
};
/// Runs `cmd` with /bin/sh, stderr folded into stdout.
inline Result sh(const std::string& cmd) {
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

}  // namespace trolley::test
