#pragma once
// Test harness for trolleyd as a separate process: temp directory, config file, spawn with
// optional resource limits / dropped capabilities, control requests, run reading.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <linux/capability.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daq/core/control.hpp"
#include "daq/log/reader.hpp"

namespace daemon_test {

using nlohmann::json;
namespace fs = std::filesystem;

inline fs::path build_dir() {
  const char* b = std::getenv("TROLLEY_BUILD_DIR");
  return b ? fs::path(b) : fs::path("build");
}
inline fs::path trolleyd_bin() { return build_dir() / "daq/trolleyd/trolleyd"; }
inline fs::path trolleyctl_bin() { return build_dir() / "tools/trolleyctl/trolleyctl"; }

struct TempDir {
  fs::path path;
  TempDir() {
    char tmpl[] = "/tmp/trolleyd-test-XXXXXX";
    path = ::mkdtemp(tmpl);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

inline std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
inline void write_text(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary);
  out << s;
}

/// Options for spawning trolleyd.
struct SpawnOptions {
  rlim_t fsize_limit = RLIM_INFINITY;   ///< RLIMIT_FSIZE (disk-full test)
  bool drop_rt_caps = false;            ///< drop CAP_SYS_NICE/CAP_IPC_LOCK, RLIMIT_MEMLOCK/RTPRIO = 0
  std::vector<std::pair<std::string, std::string>> env;  ///< extra environment (NOTIFY_SOCKET ...)
  /// Runs trolleyd through this command line (argv prefix), e.g. sandbox_exec --unit ... --.
  std::vector<std::string> wrapper;
};

class Daemon {
 public:
  Daemon(const fs::path& config, const fs::path& socket, const fs::path& log_file, SpawnOptions opt = {})
      : socket_(socket), log_(log_file) {
    // The wrapper's argv is built before fork(): the child of a threaded test only execs.
    std::vector<std::string> args = opt.wrapper;
    if (!args.empty()) args.insert(args.end(), {trolleyd_bin().string(), "--config", config.string()});
    std::vector<char*> wrapped;
    for (auto& a : args) wrapped.push_back(a.data());
    if (!wrapped.empty()) wrapped.push_back(nullptr);
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      ::dup2(fd, 2);
      ::dup2(fd, 1);
      if (opt.fsize_limit != RLIM_INFINITY) {
        rlimit rl{opt.fsize_limit, opt.fsize_limit};
        ::setrlimit(RLIMIT_FSIZE, &rl);
      }
      if (opt.drop_rt_caps) {
        rlimit zero{0, 0};
        ::setrlimit(RLIMIT_MEMLOCK, &zero);
        ::setrlimit(RLIMIT_RTPRIO, &zero);
        ::prctl(PR_CAPBSET_DROP, CAP_SYS_NICE, 0, 0, 0);
        ::prctl(PR_CAPBSET_DROP, CAP_IPC_LOCK, 0, 0, 0);
      }
      for (const auto& [k, v] : opt.env) ::setenv(k.c_str(), v.c_str(), 1);
      if (!wrapped.empty()) {
        ::execv(wrapped[0], wrapped.data());
        ::_exit(127);
      }
      ::execl(trolleyd_bin().c_str(), "trolleyd", "--config", config.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  ~Daemon() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  /// Waits until the control socket answers `ping`.
  bool wait_ready(double timeout_s = 10) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      json r;
      std::string e;
      if (daq_request(json{{"cmd", "ping"}}, r, e) && r.value("ok", false)) return true;
      int st;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        exited_ = true;
        status_ = st;
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }
  bool daq_request(const json& req, json& reply, std::string& error, int timeout_ms = 10000) {
    return trolley::daq::control_request(socket_, req, reply, error, timeout_ms);
  }
  json ctl(const json& req, int timeout_ms = 30000) {
    json r;
    std::string e;
    if (!daq_request(req, r, e, timeout_ms)) return json{{"ok", false}, {"error", "transport: " + e}};
    return r;
  }
  void signal(int sig) { ::kill(pid_, sig); }
  /// Waits for exit; returns the wait status or -1 on timeout.
  int wait_exit(double timeout_s = 20) {
    if (exited_) return status_;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      int st;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        exited_ = true;
        status_ = st;
        return st;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
  std::string log() const { return read_text(log_); }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  fs::path socket_, log_;
  bool exited_ = false;
  int status_ = 0;
};

/// Polls `pred` every 50 ms until it holds or `timeout_s` passed; returns whether it held.
inline bool wait_for(const std::function<bool()>& pred, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return pred();
}

/// Runs a command line, returns {exit code, stdout}.
inline std::pair<int, std::string> run_cmd(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return {-1, ""};
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = ::pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

/// Records of a run, counted by type and source, plus all headers.
struct RunContent {
  std::map<trolley::log::RecordType, uint64_t> by_type;
  std::vector<trolley::log::RecordHeader> headers;
  std::vector<std::vector<std::byte>> payloads;
  trolley::log::ReadStats stats;
  trolley::log::Manifest manifest;
  bool manifest_ok = false;
};
inline RunContent read_run(const fs::path& dir, bool keep_payloads = true) {
  RunContent c;
  trolley::log::RunReader r;
  std::string err;
  EXPECT_TRUE(r.open(dir, err)) << err;
  trolley::log::RecordView v;
  while (r.next(v)) {
    ++c.by_type[v.header.type];
    c.headers.push_back(v.header);
    if (keep_payloads) c.payloads.emplace_back(v.payload.begin(), v.payload.end());
  }
  c.stats = r.stats();
  c.manifest = r.manifest();
  c.manifest_ok = r.manifest_ok();
  return c;
}

}  // namespace daemon_test
