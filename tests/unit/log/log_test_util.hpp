#pragma once
// Helpers shared by the log tests: temporary run directories and deterministic records.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "daq/log/records.hpp"

namespace trolley::log::testing {

/// A fresh directory under $TMPDIR (or /tmp), removed when the object goes out of scope.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    const char* base = std::getenv("TMPDIR");
    std::string tmpl = std::string(base && *base ? base : "/tmp") + "/trolley-" + tag + "-XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    if (::mkdtemp(buf.data())) path_ = buf.data();
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// A record whose every field and payload byte is a function of (seed, index): tests regenerate
/// the expected record from the index alone instead of trusting the writer.
struct GenRecord {
  RecordHeader header;
  std::vector<std::byte> payload;
};
inline GenRecord gen_record(uint64_t seed, uint64_t i, size_t max_len = 300) {
  std::mt19937_64 rng(seed * 1000003u + i);
  GenRecord r;
  r.header.type = static_cast<RecordType>(1 + rng() % 11);
  r.header.source = static_cast<uint16_t>(rng() % 4);
  r.header.flags = static_cast<uint32_t>(rng() % 8);
  r.header.sequence = i;
  r.header.host_time = HostTime::from_ns(static_cast<int64_t>(i) * 1'000'000 + static_cast<int64_t>(rng() % 1000));
  r.header.gps_time_ns = (rng() % 5 == 0) ? kUnknownTimeNs : static_cast<int64_t>(rng() >> 2);
  r.payload.resize(static_cast<size_t>(rng() % (max_len + 1)));
  for (auto& b : r.payload) b = std::byte(static_cast<uint8_t>(rng()));
  r.header.payload_len = static_cast<uint32_t>(r.payload.size());
  return r;
}

inline bool same(const RecordHeader& a, const RecordHeader& b) {
  return a.type == b.type && a.source == b.source && a.flags == b.flags && a.payload_len == b.payload_len &&
         a.sequence == b.sequence && a.host_time == b.host_time && a.gps_time_ns == b.gps_time_ns;
}

}  // namespace trolley::log::testing
