#include "timing/pps_kernel.hpp"

#include <errno.h>
#include <fcntl.h>
#include <string.h>
#include <sys/timepps.h>
#include <unistd.h>

namespace trolley::timing {
namespace {

class RealPpsApi final : public PpsKernelApi {
 public:
  RealPpsApi(int fd, pps_handle_t h) : fd_(fd), handle_(h) {}
  ~RealPpsApi() override {
    time_pps_destroy(handle_);
    ::close(fd_);
  }
  int fetch(Duration timeout, PpsFetchResult& out) override {
    pps_info_t info{};
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(timeout.ns() / 1000000000);
    ts.tv_nsec = static_cast<long>(timeout.ns() % 1000000000);
    if (time_pps_fetch(handle_, PPS_TSFMT_TSPEC, &info, &ts) != 0) return errno;
    out.assert_sequence = info.assert_sequence;
    out.clear_sequence = info.clear_sequence;
    out.assert_time = UnixTime::from_ns(static_cast<int64_t>(info.assert_tu.tspec.tv_sec) * 1000000000 +
                                        info.assert_tu.tspec.tv_nsec);
    out.clear_time = UnixTime::from_ns(static_cast<int64_t>(info.clear_tu.tspec.tv_sec) * 1000000000 +
                                       info.clear_tu.tspec.tv_nsec);
    return 0;
  }

 private:
  int fd_;
  pps_handle_t handle_;
};

}  // namespace

std::unique_ptr<PpsKernelApi> open_kernel_pps(const std::string& device, bool capture_clear, std::string& error) {
  const int fd = ::open(device.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) {
    error = device + ": open: " + strerror(errno);
    return nullptr;
  }
  pps_handle_t h{};
  if (time_pps_create(fd, &h) != 0) {
    error = device + ": time_pps_create: " + strerror(errno);
    ::close(fd);
    return nullptr;
  }
  int caps = 0;
  const int want = PPS_CAPTUREASSERT | (capture_clear ? PPS_CAPTURECLEAR : 0);
  if (time_pps_getcap(h, &caps) != 0 || (caps & want) != want || !(caps & PPS_CANWAIT)) {
    error = device + ": PPS capabilities lack " + (capture_clear ? "assert+clear" : "assert") + " capture or CANWAIT";
    time_pps_destroy(h);
    ::close(fd);
    return nullptr;
  }
  pps_params_t params{};
  if (time_pps_getparams(h, &params) != 0) {
    error = device + ": time_pps_getparams: " + strerror(errno);
    time_pps_destroy(h);
    ::close(fd);
    return nullptr;
  }
  params.mode = want | PPS_TSFMT_TSPEC;
  if (time_pps_setparams(h, &params) != 0) {
    error = device + ": time_pps_setparams: " + strerror(errno);
    time_pps_destroy(h);
    ::close(fd);
    return nullptr;
  }
  return std::make_unique<RealPpsApi>(fd, h);
}

KernelPpsSource::KernelPpsSource(std::unique_ptr<PpsKernelApi> api, bool report_clear, HostClocks& clocks)
    : api_(std::move(api)), report_clear_(report_clear), clocks_(clocks) {}

std::optional<PpsEdge> KernelPpsSource::wait(Duration timeout) {
  if (pending_) {
    auto e = pending_;
    pending_.reset();
    ++stats_.edges;
    return e;
  }
  if (!api_) return std::nullopt;
  const HostTime deadline = clocks_.monotonic() + timeout;
  for (;;) {
    Duration left = deadline - clocks_.monotonic();
    if (left < Duration{}) left = Duration{};
    PpsFetchResult r;
    const int err = api_->fetch(left, r);
    if (err == ETIMEDOUT) {
      ++stats_.timeouts;
      return std::nullopt;
    }
    if (err == EINTR) continue;
    if (err != 0) {
      ++stats_.errors;
      error_ = std::string("time_pps_fetch: ") + strerror(err);
      return std::nullopt;
    }
    if (!have_last_) {
      // The first fetch returns after one fresh edge; the other kind's stamp may be from long
      // ago. Only the edge with the later stamp counts as new (sequence 0: none seen yet).
      have_last_ = true;
      last_ = r;
      const bool assert_newer = r.clear_sequence == 0 || r.assert_time >= r.clear_time;
      if (r.assert_sequence != 0 && assert_newer) last_.assert_sequence = r.assert_sequence - 1;
      if (r.clear_sequence != 0 && !assert_newer) last_.clear_sequence = r.clear_sequence - 1;
    }
    std::optional<PpsEdge> a, c;
    if (r.assert_sequence != last_.assert_sequence) {
      if (r.assert_sequence > last_.assert_sequence + 1) stats_.missed_edges += r.assert_sequence - last_.assert_sequence - 1;
      a = PpsEdge{r.assert_sequence, true, PpsClockDomain::Realtime, r.assert_time.ns(), {}, {}};
      convert_to_host(*a, clocks_);
    }
    if (report_clear_ && r.clear_sequence != last_.clear_sequence) {
      if (r.clear_sequence > last_.clear_sequence + 1) stats_.missed_edges += r.clear_sequence - last_.clear_sequence - 1;
      c = PpsEdge{r.clear_sequence, false, PpsClockDomain::Realtime, r.clear_time.ns(), {}, {}};
      convert_to_host(*c, clocks_);
    }
    last_ = r;
    if (a && c) {  // both changed in one fetch: return the earlier first
      if (c->raw_stamp_ns < a->raw_stamp_ns) std::swap(a, c);
      pending_ = c;
      ++stats_.edges;
      return a;
    }
    if (a || c) {
      ++stats_.edges;
      return a ? a : c;
    }
    // Woken without a new edge of a kind we report: keep waiting.
    if (deadline - clocks_.monotonic() <= Duration{}) {
      ++stats_.timeouts;
      return std::nullopt;
    }
  }
}

}  // namespace trolley::timing
