#pragma once
// trolleyd's own messages: one line per event on stderr, prefixed with the systemd/syslog
// priority ("<3>" error, "<4>" warning, "<5>" notice, "<6>" info, "<7>" debug; sd-daemon(3)), so
// journald keeps the level. Repeats of the same message key are rate-limited: the first is
// printed, further ones inside the window are only counted, and the next one after the window
// says how many were suppressed ("... (repeated 41 times)"). Thread-safe.
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>

#include "timing/time.hpp"

namespace trolley::daq {

enum class Priority : int { Error = 3, Warning = 4, Notice = 5, Info = 6, Debug = 7 };

class Journal {
 public:
  /// `out` defaults to stderr; `window` is the suppression window per key (default 10 s: a
  /// failing device reconnects every ~1 s and must not write a line each time).
  explicit Journal(std::FILE* out = stderr, Duration window = Duration::from_s(10));

  /// Writes "<p>text" now. Never rate-limited.
  void log(Priority p, std::string_view text);
  /// Rate-limited by `key` (e.g. "gps0.reconnect"): returns true when the line was written.
  bool log_limited(std::string_view key, Priority p, std::string_view text, HostTime now = host_now());
  /// Lines suppressed so far (all keys), for status.
  uint64_t suppressed() const;

 private:
  struct Entry {
    HostTime window_start;
    uint64_t suppressed = 0;
  };
  void write_line(Priority p, std::string_view text, uint64_t repeated);
  std::FILE* out_;
  Duration window_;
  mutable std::mutex mu_;
  std::unordered_map<std::string, Entry> entries_;
  uint64_t suppressed_total_ = 0;
};

/// The daemon-wide journal (stderr).
Journal& journal();

}  // namespace trolley::daq
