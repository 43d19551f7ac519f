// The driver's hot path (read -> raw record -> framing -> decoding -> time message -> fix) does not
// allocate after start-up: global operator new is replaced in this test binary and counts while
// the stream serves the measured reads (driver thread only).
// GCC flags free() in the replaced operator delete as "mismatched" with inlined library code that
// it sees calling operator new; the pair below is consistent (malloc / free).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <new>
#include <sstream>
#include <thread>

#include "drivers/nmea/nmea_driver.hpp"
#include "tests/unit/nmea/nmea_test_util.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<uint64_t> g_allocs{0};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace trolley;

namespace {

class CountingSink final : public log::RecordSink {
 public:
  bool push(log::RecordType type, HostTime, std::span<const std::byte>, uint32_t) override {
    counts[static_cast<size_t>(type) % counts.size()].fetch_add(1);
    return true;
  }
  std::array<std::atomic<uint64_t>, 16> counts{};
};

/// Serves `data` in fixed chunks from memory; counting is on from read `warmup` to the end.
class MemoryStream final : public io::ByteStream {
 public:
  MemoryStream(std::string data, size_t chunk, size_t warmup) : data_(std::move(data)), chunk_(chunk), warmup_(warmup) {}
  bool open(std::string&) override { return open_ = true; }
  void close() override { open_ = false; }
  bool is_open() const override { return open_; }
  io::ReadResult read(std::span<std::byte> buf, Duration) override {
    io::ReadResult r;
    if (reads_++ == warmup_) g_counting = true;
    if (pos_ >= data_.size()) {
      g_counting = false;
      done = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      return r;  // Timeout
    }
    const size_t n = std::min({chunk_, buf.size(), data_.size() - pos_});
    std::memcpy(buf.data(), data_.data() + pos_, n);
    pos_ += n;
    r.status = io::ReadResult::Status::Data;
    r.bytes = n;
    r.first_byte_time = HostTime::from_ns(static_cast<int64_t>(pos_) * 86806);
    return r;
  }
  bool write(std::span<const std::byte>, std::string&) override { return true; }
  std::string describe() const override { return "memory"; }
  std::atomic<bool> done{false};

 private:
  std::string data_;
  size_t chunk_, warmup_, pos_ = 0, reads_ = 0;
  bool open_ = false;
};

}  // namespace

TEST(NmeaDriverAlloc, NoAllocationPerByteOrPerGoodSentence) {
  std::istringstream in(nmea::test::read_file("tests/data/external/gpsd/ublox-zed-f9p-nmea.log"));
  std::string line, data;
  while (std::getline(in, line))
    if (!line.empty() && line[0] == '$') data += line + "\n";
  ASSERT_GT(data.size(), 50000u);
  MemoryStream s(data, 64, 20);
  CountingSink sink;
  nmea::NmeaDriverConfig cfg;
  cfg.char_time = Duration::from_ns(86806);
  cfg.read_timeout = Duration::from_ms(5);
  cfg.reference = GpsTime::from_ns(int64_t{1239064796} * 1000000000);  // 2019-04-12
  nmea::NmeaDriver d(s, sink, cfg);
  {
    std::jthread t([&](std::stop_token st) { d.run(st); });
    while (!s.done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(g_allocs.load(), 0u);
  EXPECT_GT(sink.counts[static_cast<size_t>(log::RecordType::GpsFix)].load(), 20u);
  EXPECT_GT(sink.counts[static_cast<size_t>(log::RecordType::TimeMessage)].load(), 50u);
  EXPECT_EQ(d.status().decode_errors, 0u);
}
