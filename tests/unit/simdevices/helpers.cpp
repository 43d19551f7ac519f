#include "helpers.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

namespace trolley::sim::devices::test {

int64_t resolution_ns(const PlayStats& st) {
  return std::max<int64_t>(5'000'000, st.max_late_ns + 1'000'000);
}

bool current_between(const std::vector<State>& states, const std::vector<uint64_t>& initial,
                     int64_t t0, int64_t t1, const std::vector<uint64_t>& got, int64_t res) {
  if (states.empty() || t0 < states.front().t.ns() + res) {
    if (got == initial) return true;
  }
  for (size_t k = 0; k < states.size(); ++k) {
    const bool started = states[k].t.ns() <= t1;
    const bool not_over = k + 1 == states.size() || states[k + 1].t.ns() + res > t0;
    if (started && not_over && got == states[k].values) return true;
  }
  return false;
}

std::vector<uint64_t> to_u64(const nlohmann::json& a) {
  std::vector<uint64_t> v;
  for (const auto& x : a) v.push_back(x.get<uint64_t>());
  return v;
}

uint16_t readme_counts(double v) {
  if (v <= -5.0) return 0;
  if (v >= 5.0) return 65535;
  return static_cast<uint16_t>(std::lround((v + 5.0) * 65535.0 / 10.0));
}

std::string nmea(const std::string& body) {
  unsigned x = 0;
  for (const char c : body) x ^= static_cast<unsigned char>(c);
  char tail[8];
  std::snprintf(tail, sizeof tail, "*%02X\r\n", x);
  return "$" + body + tail;
}

std::string source_path(const std::string& rel) {
  const char* root = std::getenv("TROLLEY_SOURCE_DIR");
  return (root != nullptr ? std::string(root) : std::string(".")) + "/" + rel;
}

TempDir::TempDir() {
  char tmpl[] = "/tmp/trolley-simdev-XXXXXX";
  const char* p = ::mkdtemp(tmpl);
  if (p != nullptr) path_ = p;
  EXPECT_FALSE(path_.empty()) << "mkdtemp failed";
}

TempDir::~TempDir() {
  // Only ever the directory mkdtemp made.
  std::error_code ec;
  if (path_.rfind("/tmp/trolley-simdev-", 0) == 0) std::filesystem::remove_all(path_, ec);
}

PythonClient::PythonClient(const std::string& script, const std::vector<std::string>& args) {
  int fds[2];
  if (::pipe(fds) != 0) return;
  const std::string path = source_path("tests/unit/simdevices/" + script);
  std::vector<std::string> argv_s{"/usr/bin/python3", path};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_ = ::fork();
  if (pid_ == 0) {
    ::dup2(fds[1], 1);
    ::close(fds[0]);
    ::close(fds[1]);
    ::execv("/usr/bin/python3", argv.data());
    ::_exit(127);
  }
  ::close(fds[1]);
  out_ = ::fdopen(fds[0], "r");
}

PythonClient::~PythonClient() {
  if (pid_ > 0) {
    ::kill(pid_, SIGTERM);  // only the child this object started
    wait();
  }
  if (out_ != nullptr) std::fclose(out_);
}

bool PythonClient::next(nlohmann::json& out) {
  if (out_ == nullptr) return false;
  std::string line;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, out_) != nullptr) {
    line += buf;
    if (!line.empty() && line.back() == '\n') break;
  }
  if (line.empty()) return false;
  out = nlohmann::json::parse(line, nullptr, false);
  EXPECT_FALSE(out.is_discarded()) << "not JSON: " << line;
  return !out.is_discarded();
}

std::vector<nlohmann::json> PythonClient::rest() {
  std::vector<nlohmann::json> all;
  nlohmann::json j;
  while (next(j)) all.push_back(j);
  return all;
}

int PythonClient::wait() {
  if (pid_ <= 0) return -1;
  int status = 0;
  ::waitpid(pid_, &status, 0);
  pid_ = -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

PlayerThread::PlayerThread(std::vector<Event> events, DeviceSet& devices)
    : source_(std::move(events)), devices_(devices) {
  thread_ = std::jthread([this](std::stop_token st) { stats_ = play(source_, devices_, st); });
}

PlayerThread::~PlayerThread() {
  thread_.request_stop();
  if (thread_.joinable()) thread_.join();
}

PlayStats PlayerThread::join() {
  if (thread_.joinable()) thread_.join();
  return stats_;
}

}  // namespace trolley::sim::devices::test
