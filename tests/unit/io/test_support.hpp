#pragma once
// Test helpers shared by the io, adc and odometer tests: a capturing RecordSink, a pymodbus
// slave process (tests/unit/io/modbus_server.py under Debian's /usr/bin/python3), pty pairs,
// temporary directories. Header-only; tests only.
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "daq/log/records.hpp"
#include "daq/log/sink.hpp"

extern char** environ;

namespace trolley::testing {

struct CapturedRecord {
  log::RecordType type;
  HostTime host_time;
  std::vector<std::byte> payload;
  uint32_t flags;
  HostTime pushed_at;  ///< CLOCK_MONOTONIC when push() was called
};

/// Keeps every record pushed; thread-safe.
class CaptureSink final : public log::RecordSink {
 public:
  bool push(log::RecordType type, HostTime host_time, std::span<const std::byte> payload, uint32_t flags) override {
    const HostTime now = host_now();
    std::lock_guard lock(mutex_);
    records_.push_back({type, host_time, {payload.begin(), payload.end()}, flags, now});
    return true;
  }
  std::vector<CapturedRecord> of(log::RecordType type) const {
    std::lock_guard lock(mutex_);
    std::vector<CapturedRecord> out;
    for (const auto& r : records_)
      if (r.type == type) out.push_back(r);
    return out;
  }
  size_t count(log::RecordType type) const { return of(type).size(); }
  std::vector<log::DeviceStatus> statuses() const {
    std::vector<log::DeviceStatus> out;
    for (const auto& r : of(log::RecordType::DeviceStatus)) {
      log::DeviceStatus s;
      if (log::DeviceStatus::decode(r.payload, s)) out.push_back(s);
    }
    return out;
  }
  /// Waits until `pred()` holds or `timeout_s` passes; returns pred().
  template <class Pred>
  static bool wait_for(Pred pred, double timeout_s = 5.0) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < until) {
      if (pred()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return pred();
  }

 private:
  mutable std::mutex mutex_;
  std::vector<CapturedRecord> records_;
};

/// A fresh directory under $TMPDIR, removed with the object.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "trolley-io-XXXXXX").string();
    path_ = mkdtemp(tmpl.data());
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// A pty pair: master fd (the "device" side the test drives) and the slave's path.
struct Pty {
  int master = -1;
  std::string slave_path;
  bool open() {
    master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) return false;
    slave_path = ptsname(master);
    return true;
  }
  void close() {
    if (master >= 0) ::close(master);
    master = -1;
  }
  ~Pty() { close(); }
};

/// A free TCP port on 127.0.0.1 (bound and released; a tiny race is acceptable in tests).
inline uint16_t free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

inline bool tcp_reachable(uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(port);
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

inline std::string source_dir() {
  const char* s = std::getenv("TROLLEY_SOURCE_DIR");
  return s ? s : ".";
}

/// tests/unit/io/modbus_server.py (pymodbus 3.0) as a child process. The JSON control file is
/// written atomically with control().
class PyModbusServer {
 public:
  explicit PyModbusServer(const std::filesystem::path& dir) : control_path_(dir / "modbus.json") {}
  ~PyModbusServer() { stop(); }

  void control(const std::string& json) {
    const auto tmp = control_path_.string() + ".tmp";
    { std::ofstream(tmp) << json; }
    std::filesystem::rename(tmp, control_path_);
  }

  /// Starts a TCP slave (on `port`, or a free one if 0); returns its port once it accepts
  /// connections (0 on failure).
  uint16_t start_tcp(uint16_t want_port = 0) {
    const uint16_t port = want_port != 0 ? want_port : free_port();
    if (!spawn({"--tcp", std::to_string(port)}, false)) return 0;
    for (int i = 0; i < 200; ++i) {
      if (tcp_reachable(port)) return port;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return 0;
  }

  /// Starts an RTU slave on a pty pair; returns the client's device path ("" on failure or when
  /// the slave says nothing for 10 s). The slave prints the path once its own end is open.
  std::string start_rtu(uint32_t baud) {
    if (!spawn({"--rtu", "--baud", std::to_string(baud)}, true)) return {};
    std::string line;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    for (char c = 0; c != '\n';) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      pollfd p{out_fd_, POLLIN, 0};
      if (left.count() <= 0 || ::poll(&p, 1, static_cast<int>(left.count())) <= 0) return {};
      if (::read(out_fd_, &c, 1) != 1) return {};
      if (c != '\n') line += c;
    }
    if (line.rfind("PORT ", 0) != 0) return {};
    return line.substr(5);
  }

  /// Number of requests the slave has seen so far.
  size_t requests() const {
    std::ifstream f(control_path_.string() + ".log");
    size_t n = 0;
    std::string l;
    while (std::getline(f, l)) ++n;
    return n;
  }

  void stop() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int st = 0;
      ::waitpid(pid_, &st, 0);
      pid_ = -1;
    }
    if (out_fd_ >= 0) ::close(out_fd_);
    out_fd_ = -1;
  }

 private:
  bool spawn(std::vector<std::string> extra, bool capture_stdout) {
    if (!std::filesystem::exists(control_path_)) control("{}");
    std::vector<std::string> args{"/usr/bin/python3", source_dir() + "/tests/unit/io/modbus_server.py", "--control",
                                  control_path_.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    int p[2] = {-1, -1};
    const std::string err_log = control_path_.string() + ".stderr";
    if (capture_stdout) {
      if (::pipe2(p, O_CLOEXEC) != 0) return false;
      posix_spawn_file_actions_adddup2(&fa, p[1], 1);
      posix_spawn_file_actions_addclose(&fa, p[0]);
    } else {  // never the test's own stdout: ctest waits for every holder of that pipe
      posix_spawn_file_actions_addopen(&fa, 1, (err_log + ".out").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    }
    posix_spawn_file_actions_addopen(&fa, 2, err_log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int rc = posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (capture_stdout) {
      ::close(p[1]);
      out_fd_ = p[0];
    }
    if (rc != 0) pid_ = -1;
    return rc == 0;
  }

  std::filesystem::path control_path_;
  pid_t pid_ = -1;
  int out_fd_ = -1;
};

}  // namespace trolley::testing
