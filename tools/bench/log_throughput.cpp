// log_throughput: figures for the record log (a benchmark, not a test; prints, never fails).
//
//   1. SpscRing: one producer thread, one consumer thread, 64 B and 4 KiB payloads through a
//      1 MiB ring (producer retries when full, so this is the sustained hand-over rate).
//   2. RunWriter to disk with fdatasync every 100 ms, beside a plain write() loop of the same
//      bytes in the same chunk size with the same fdatasync cadence, to the same directory, in
//      the same run (interleaved, best of rounds). The ratio writer/plain shows the writer's own
//      cost (encoding, CRC32C, batching, rotation); target >= 0.8. A plain loop without fdatasync
//      (page cache only) is printed for context.
//
// usage: log_throughput [--dir DIR] [--mib N] [--rounds R]   (defaults: $TMPDIR or /tmp, 256, 2)
// BENCH_SEG_MIB=N in the environment overrides the writer's segment size (default 64 MiB).
#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "daq/log/records.hpp"
#include "daq/log/ring.hpp"
#include "daq/log/writer.hpp"

using namespace trolley;
using namespace trolley::log;

namespace {

/// CPU time (user + system) of the whole process, s.
double cpu_s() {
  rusage ru{};
  ::getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void ring_bench(size_t payload, uint64_t n) {
  SpscRing ring(1 << 20);
  std::vector<std::byte> p(payload, std::byte{0x42});
  std::atomic<bool> done{false};
  uint64_t got = 0, sum = 0;
  const double t0 = now_s();
  std::thread consumer([&] {
    auto fn = [&](const RecordHeader& h, std::span<const std::byte> pl) {
      sum += h.sequence + static_cast<uint64_t>(pl[0]);
      ++got;
    };
    while (!done.load(std::memory_order_acquire) || !ring.empty())
      if (ring.drain(fn, 1024) == 0) std::this_thread::yield();
    ring.drain(fn);
  });
  RecordHeader h;
  h.type = RecordType::RawBytes;
  for (uint64_t i = 0; i < n; ++i) {
    h.sequence = i;
    while (!ring.try_push(h, p)) std::this_thread::yield();
  }
  done.store(true, std::memory_order_release);
  consumer.join();
  const double dt = now_s() - t0;
  std::printf("ring   %5zu B payload: %10.0f records/s  %8.1f MB/s payload  (%llu records, %.2f s)%s\n", payload,
              static_cast<double>(got) / dt, static_cast<double>(got * payload) / dt / 1e6,
              static_cast<unsigned long long>(got), dt, got == n ? "" : "  COUNT MISMATCH");
  (void)sum;
}

struct Pass {
  double mbps = 0;
  double cpu_s_per_gb = 0;  ///< process CPU seconds per GB written
};

/// Plain write() of `total` bytes in `chunk`-sized pieces, fdatasync every `sync_ms` (<0: never,
/// one at the end only). MB/s including the final fdatasync.
Pass plain_write(const std::filesystem::path& file, const std::vector<std::byte>& chunk, uint64_t total, int sync_ms) {
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    std::perror("open");
    return {};
  }
  const double t0 = now_s(), c0 = cpu_s();
  double last_sync = t0;
  uint64_t done = 0;
  while (done < total) {
    const size_t n = static_cast<size_t>(std::min<uint64_t>(chunk.size(), total - done));
    if (::write(fd, chunk.data(), n) != static_cast<ssize_t>(n)) {
      std::perror("write");
      break;
    }
    done += n;
    if (sync_ms >= 0 && now_s() - last_sync >= sync_ms * 1e-3) {
      ::fdatasync(fd);
      last_sync = now_s();
    }
  }
  ::fdatasync(fd);
  const double dt = now_s() - t0, dc = cpu_s() - c0;
  ::close(fd);
  std::filesystem::remove(file);
  return {static_cast<double>(done) / dt / 1e6, dc / (static_cast<double>(done) / 1e9)};
}

struct WriterResult {
  double mbps = 0, recs_per_s = 0, cpu_s_per_gb = 0;
  uint64_t syncs = 0, segments = 0;
  double max_sync_ms = 0;
};

WriterResult writer_write(const std::filesystem::path& dir, size_t payload, uint64_t total) {
  WriterOptions opt;  // defaults: 64 MiB segments, fdatasync every 100 ms, 1 MiB batches
  if (const char* e = std::getenv("BENCH_SEG_MIB")) opt.segment_max_bytes = std::strtoull(e, nullptr, 10) << 20;
  std::string err;
  std::filesystem::remove_all(dir);
  std::vector<std::byte> p(payload);
  for (size_t i = 0; i < payload; ++i) p[i] = std::byte(static_cast<uint8_t>(i * 7));
  RecordHeader h;
  h.type = RecordType::RawBytes;
  h.source = 1;
  const uint64_t n = total / encoded_size(payload);
  WriterResult r;
  auto w = RunWriter::create(dir, Manifest{}, opt, err);
  if (!w) {
    std::fprintf(stderr, "writer: %s\n", err.c_str());
    return r;
  }
  // Sustained rate: from the first append to the last record being fdatasync'ed (flush); the
  // one-off manifest writes of create() and close() are not part of it.
  const double t0 = now_s(), c0 = cpu_s();
  for (uint64_t i = 0; i < n; ++i) {
    h.sequence = i;
    h.host_time = HostTime::from_ns(static_cast<int64_t>(i) * 1000);
    if (!w->append(h, p)) {
      std::fprintf(stderr, "writer: %s\n", w->error().c_str());
      break;
    }
  }
  w->flush();
  const double dt = now_s() - t0, dc = cpu_s() - c0;
  w->close();
  r.mbps = static_cast<double>(w->counters().bytes) / dt / 1e6;
  r.recs_per_s = static_cast<double>(w->counters().records) / dt;
  r.cpu_s_per_gb = dc / (static_cast<double>(w->counters().bytes) / 1e9);
  r.syncs = w->counters().syncs;
  r.segments = w->counters().segments;
  r.max_sync_ms = static_cast<double>(w->counters().max_sync_ns) * 1e-6;
  std::filesystem::remove_all(dir);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const char* tmp = std::getenv("TMPDIR");
  std::filesystem::path base = tmp && *tmp ? tmp : "/tmp";
  uint64_t mib = 256;
  int rounds = 2;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--dir" && i + 1 < argc) base = argv[++i];
    else if (a == "--mib" && i + 1 < argc) mib = std::strtoull(argv[++i], nullptr, 10);
    else if (a == "--rounds" && i + 1 < argc) rounds = std::max(1, std::atoi(argv[++i]));
    else {
      std::fprintf(stderr, "usage: log_throughput [--dir DIR] [--mib N] [--rounds R]\n");
      return 2;
    }
  }
  std::printf("== SpscRing (1 MiB, 1 producer + 1 consumer thread) ==\n");
  ring_bench(64, 4'000'000);
  ring_bench(4096, 300'000);

  const auto dir = base / ("trolley-bench-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const uint64_t total = mib << 20;
  std::printf("== disk: %llu MiB per pass in %s, fdatasync every 100 ms ==\n", static_cast<unsigned long long>(mib),
              dir.c_str());
  for (size_t payload : {size_t{256}, size_t{4096}}) {
    // The plain loop writes the writer's own record bytes, in the writer's batch size.
    std::vector<std::byte> chunk(1 << 20);
    {
      RecordHeader h;
      std::vector<std::byte> p(payload, std::byte{0x11});
      size_t off = 0;
      while (off + encoded_size(payload) <= chunk.size()) off += encode_record(h, p, std::span(chunk).subspan(off));
      chunk.resize(off);
    }
    Pass best_plain;
    WriterResult best_writer;
    for (int r = 0; r < rounds; ++r) {
      // Alternate the order so neither side always follows the other's writeback.
      WriterResult wr;
      Pass pl;
      if (r % 2 == 0) {
        pl = plain_write(dir / "plain.bin", chunk, total, 100);
        wr = writer_write(dir / "run", payload, total);
      } else {
        wr = writer_write(dir / "run", payload, total);
        pl = plain_write(dir / "plain.bin", chunk, total, 100);
      }
      if (pl.mbps > best_plain.mbps) best_plain = pl;
      if (wr.mbps > best_writer.mbps) best_writer = wr;
    }
    const Pass nosync = plain_write(dir / "plain.bin", chunk, total, -1);
    std::printf("records of %4zu B payload (best of %d):\n", payload, rounds);
    std::printf("  plain write() + fdatasync/100 ms : %8.1f MB/s                          CPU %.2f s/GB\n", best_plain.mbps,
                best_plain.cpu_s_per_gb);
    std::printf("  RunWriter (fdatasync/100 ms)     : %8.1f MB/s  %10.0f records/s  CPU %.2f s/GB  (%llu syncs, max %.1f ms, %llu segments)\n",
                best_writer.mbps, best_writer.recs_per_s, best_writer.cpu_s_per_gb,
                static_cast<unsigned long long>(best_writer.syncs), best_writer.max_sync_ms,
                static_cast<unsigned long long>(best_writer.segments));
    std::printf("  ratio writer / plain             : %8.2f  (target >= 0.80)\n",
                best_plain.mbps > 0 ? best_writer.mbps / best_plain.mbps : 0.0);
    std::printf("  (plain write() without periodic fdatasync, one at the end: %.1f MB/s)\n", nosync.mbps);
  }
  double load[3] = {};
  if (::getloadavg(load, 3) > 0) std::printf("(load average during the run: %.1f on %u cores; figures are wall-clock)\n", load[0], std::thread::hardware_concurrency());
  std::filesystem::remove_all(dir);
  return 0;
}
