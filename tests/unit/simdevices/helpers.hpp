#pragma once
// Shared pieces of the device-emulation tests: a stub event source, a child process whose
// stdout lines are JSON objects (the Python clients), NMEA sentence building, a temp directory.
#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "tools/trolley-sim/devices/devices.hpp"

namespace trolley::sim::devices::test {

/// Plays a fixed list of events (already in host-time order).
class StubSource final : public EventSource {
 public:
  explicit StubSource(std::vector<Event> events) : events_(std::move(events)) {}
  bool next(Event& ev) override {
    if (i_ >= events_.size()) return false;
    ev = events_[i_++];
    return true;
  }

 private:
  std::vector<Event> events_;
  size_t i_ = 0;
};

/// The player applies an event at its time or later (it measures by how much: max_late_ns); the
/// time resolution of "the register value at that time" is that lateness plus 1 ms for the
/// register update after it, and at least 5 ms.
int64_t resolution_ns(const PlayStats& st);

/// A register image that holds from `t` until the next state's `t`.
struct State {
  HostTime t;
  std::vector<uint64_t> values;
};

/// True if `got` equals a state that was current at some instant of [t0 - res, t1] (`initial`
/// before the first state).
bool current_between(const std::vector<State>& states, const std::vector<uint64_t>& initial,
                     int64_t t0, int64_t t1, const std::vector<uint64_t>& got, int64_t res);

std::vector<uint64_t> to_u64(const nlohmann::json& a);

/// drivers/adc/README.md: 0x0000 = -5 V, 0xFFFF = +5 V (volts = raw * 10 / 65535 - 5), computed
/// here from the document, not with the model's adc_counts().
uint16_t readme_counts(double volts);

/// "$" + body + "*HH\r\n" with the NMEA XOR checksum.
std::string nmea(const std::string& body);

/// Absolute path of a file in the source tree (TROLLEY_SOURCE_DIR, else the working dir).
std::string source_path(const std::string& rel);

/// A fresh directory under /tmp (mkdtemp), removed with its contents at destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

/// /usr/bin/python3 running a script from this folder; stdout is read line by line as JSON.
class PythonClient {
 public:
  PythonClient(const std::string& script, const std::vector<std::string>& args);
  ~PythonClient();
  /// Next JSON line; false at EOF. Lines that are not JSON fail the test.
  bool next(nlohmann::json& out);
  /// Reads everything up to EOF.
  std::vector<nlohmann::json> rest();
  /// Waits for the process; its exit status (0 = ok).
  int wait();

 private:
  int pid_ = -1;
  FILE* out_ = nullptr;
};

/// Runs play() in a thread; stops and joins at destruction.
class PlayerThread {
 public:
  PlayerThread(std::vector<Event> events, DeviceSet& devices);
  ~PlayerThread();
  /// Waits until the source is exhausted and returns the stats.
  PlayStats join();

 private:
  StubSource source_;
  DeviceSet& devices_;
  PlayStats stats_;
  std::jthread thread_;
};

}  // namespace trolley::sim::devices::test
