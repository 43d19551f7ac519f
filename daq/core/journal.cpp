#include "daq/core/journal.hpp"

namespace trolley::daq {

Journal::Journal(std::FILE* out, Duration window) : out_(out), window_(window) {}

void Journal::write_line(Priority p, std::string_view text, uint64_t repeated) {
  // One fwrite per line so lines of different threads never interleave; newlines inside the
  // text would split one event into several journal entries, so they are replaced.
  std::string line = "<" + std::to_string(static_cast<int>(p)) + ">";
  line.reserve(line.size() + text.size() + 32);
  for (char c : text) line.push_back(c == '\n' || c == '\r' ? ' ' : c);
  if (repeated > 0) line += " (repeated " + std::to_string(repeated) + " times)";
  line.push_back('\n');
  std::fwrite(line.data(), 1, line.size(), out_);
  std::fflush(out_);
}

void Journal::log(Priority p, std::string_view text) {
  std::lock_guard lock(mu_);
  write_line(p, text, 0);
}

bool Journal::log_limited(std::string_view key, Priority p, std::string_view text, HostTime now) {
  std::lock_guard lock(mu_);
  auto [it, fresh] = entries_.try_emplace(std::string(key));
  Entry& e = it->second;
  if (!fresh && now - e.window_start < window_) {
    ++e.suppressed;
    ++suppressed_total_;
    return false;
  }
  write_line(p, text, e.suppressed);
  e.window_start = now;
  e.suppressed = 0;
  return true;
}

uint64_t Journal::suppressed() const {
  std::lock_guard lock(mu_);
  return suppressed_total_;
}

Journal& journal() {
  static Journal j;
  return j;
}

}  // namespace trolley::daq
