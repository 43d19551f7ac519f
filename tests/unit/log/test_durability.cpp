// Power cut (SIGKILL of a writing child) and disk full (RLIMIT_FSIZE in a child). Both run the
// writer in a forked child so the test process itself is never killed or limited.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <thread>

#include "daq/log/reader.hpp"
#include "daq/log/writer.hpp"
#include "tests/unit/log/log_test_util.hpp"

using namespace trolley;
using namespace trolley::log;
using namespace trolley::log::testing;

namespace {
constexpr uint64_t kSeed = 77;

/// Checks a record read back against the generator (everything but the host time, which the
/// child took from the real clock).
bool intact(const RecordView& v) {
  const auto r = gen_record(kSeed, v.header.sequence);
  return v.header.type == r.header.type && v.header.source == r.header.source &&
         v.header.flags == r.header.flags && v.header.gps_time_ns == r.header.gps_time_ns &&
         std::equal(v.payload.begin(), v.payload.end(), r.payload.begin(), r.payload.end());
}

bool write_all(int fd, const void* p, size_t n) {
  return ::write(fd, p, n) == static_cast<ssize_t>(n);
}
}  // namespace

TEST(PowerCut, SigkillWhileWritingLosesAtMostTheLastSyncInterval) {
  TempDir tmp("log-powercut");
  const auto dir = tmp.path() / "run";
  const Duration interval = Duration::from_ms(100);
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(ready[0]);
    WriterOptions opt;
    opt.fdatasync_interval = interval;
    // No rotation here (it flushes too and would hide a writer that ignores the interval);
    // rotation is covered by the round-trip tests.
    std::string err;
    auto w = RunWriter::create(dir, Manifest{}, opt, err);
    if (!w) ::_exit(3);
    // ~5000 records/s of 0..300 B (~0.75 MB/s): the 1 MiB buffer alone would hold more than a
    // second, so only the interval-driven write + fdatasync makes the age bound hold.
    for (uint64_t i = 0;; ++i) {
      auto r = gen_record(kSeed, i);
      r.header.host_time = host_now();
      if (!w->append(r.header, r.payload)) ::_exit(4);
      if (i % 50 == 49) {
        w->poll();
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      if (i == 1000) {
        const char c = 'r';
        if (!write_all(ready[1], &c, 1)) ::_exit(5);
      }
    }
  }
  ::close(ready[1]);
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1) << "child did not start writing";
  ::close(ready[0]);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  const HostTime t_kill = host_now();
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "child exited early: " << status;

  RunReader rd;
  std::string err;
  ASSERT_TRUE(rd.open(dir, err)) << err;
  ASSERT_TRUE(rd.manifest_ok()) << rd.manifest_error();
  EXPECT_TRUE(rd.manifest().interrupted);
  RecordView v;
  uint64_t expect = 0, bad = 0;
  HostTime last;
  while (rd.next(v)) {
    if (v.header.sequence != expect || !intact(v)) ++bad;
    expect = v.header.sequence + 1;
    last = v.header.host_time;
  }
  const auto st = rd.stats();
  EXPECT_EQ(bad, 0u) << "every record read must be the one written, in order, none missing";
  EXPECT_GT(expect, 1000u);
  EXPECT_EQ(st.corrupt_spans, 0u);
  // The tail (if the kill cut a write) is reported as truncation, at most one batch.
  EXPECT_LE(st.truncated_tail_bytes, size_t{1} << 20);
  // Every record older than the interval was written; 400 ms allow for the child not being
  // scheduled on the 2 shared cores (and ASan). Without interval-driven writes the newest record
  // on disk would be ~1.3 s old (buffer fill time at this rate).
  const Duration age = t_kill - last;
  EXPECT_LT(age, interval + Duration::from_ms(400)) << "newest record on disk is " << age.seconds() << " s old";
}

TEST(DiskFull, FileSizeLimitStopsRecordingCleanlyAndLeavesAValidLog) {
  TempDir tmp("log-diskfull");
  const auto dir = tmp.path() / "run";
  constexpr rlim_t kLimit = 300 << 10;  // not a multiple of any record size
  int res[2];
  ASSERT_EQ(::pipe(res), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(res[0]);
    ::signal(SIGXFSZ, SIG_IGN);  // documented requirement of RunWriter's user
    rlimit lim{kLimit, kLimit};
    if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) ::_exit(3);
    WriterOptions opt;
    opt.buffer_bytes = 64 << 10;
    std::string err;
    auto w = RunWriter::create(dir, Manifest{}, opt, err);
    if (!w) ::_exit(4);
    uint64_t appended = 0;
    for (uint64_t i = 0; i < 1'000'000; ++i) {
      const auto r = gen_record(kSeed, i);
      if (!w->append(r.header, r.payload)) break;
      ++appended;
    }
    const bool failed = w->state() == WriterState::Failed;
    const bool closed_ok = w->close();
    const uint64_t written = w->counters().records;
    const std::string e = w->error();
    const uint64_t msg[4] = {failed ? 1u : 0u, written, appended, closed_ok ? 1u : 0u};
    if (!write_all(res[1], msg, sizeof msg) || !write_all(res[1], e.data(), e.size())) ::_exit(5);
    ::_exit(0);
  }
  ::close(res[1]);
  uint64_t msg[4] = {};
  ASSERT_EQ(::read(res[0], msg, sizeof msg), static_cast<ssize_t>(sizeof msg));
  char ebuf[512] = {};
  const ssize_t en = ::read(res[0], ebuf, sizeof ebuf - 1);
  ::close(res[0]);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
  const std::string error(ebuf, en > 0 ? static_cast<size_t>(en) : 0);
  EXPECT_EQ(msg[0], 1u) << "writer must be in the Failed state";
  EXPECT_NE(error.find("EFBIG"), std::string::npos) << error;
  EXPECT_EQ(msg[3], 0u) << "close() must report the failure";
  const uint64_t written = msg[1];
  EXPECT_GT(written, 100u);
  EXPECT_GE(msg[2], written);

  RunReader rd;
  std::string err;
  ASSERT_TRUE(rd.open(dir, err)) << err;
  ASSERT_TRUE(rd.manifest_ok()) << rd.manifest_error();
  EXPECT_TRUE(rd.manifest().interrupted);
  EXPECT_NE(rd.manifest().stop_reason.find("EFBIG"), std::string::npos) << rd.manifest().stop_reason;
  RecordView v;
  uint64_t n = 0, bad = 0;
  while (rd.next(v)) {
    if (v.header.sequence != n || !intact(v)) ++bad;
    ++n;
  }
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(n, written) << "exactly the records the writer says it wrote";
  const auto st = rd.stats();
  EXPECT_TRUE(st.clean()) << "truncated to the last whole record: no torn tail, no corruption; tail bytes "
                          << st.truncated_tail_bytes;
  EXPECT_LE(std::filesystem::file_size(rd.segment_files().at(0)), kLimit);
}
