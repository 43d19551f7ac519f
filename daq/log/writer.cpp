#include "daq/log/writer.hpp"

#include <fcntl.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "daq/log/segment.hpp"
#include "trolley/version.hpp"

namespace trolley::log {
namespace {
std::string errno_text(int e) {
  const char* name = e == ENOSPC ? "ENOSPC" : e == EFBIG ? "EFBIG" : e == EIO ? "EIO" : e == EDQUOT ? "EDQUOT" : nullptr;
  std::string s = std::strerror(e);
  if (name) s += std::string(" (") + name + ")";
  return s;
}
void add(std::atomic<uint64_t>& a, uint64_t d) { a.fetch_add(d, std::memory_order_relaxed); }
constexpr uint64_t kClockEvery = 32;
}  // namespace

// ---- creation / teardown ------------------------------------------------------------------------

std::unique_ptr<RunWriter> RunWriter::create(const std::filesystem::path& run_dir, const Manifest& manifest,
                                             const WriterOptions& options, std::string& error) {
  std::unique_ptr<RunWriter> w(new RunWriter());
  w->dir_ = run_dir;
  w->opt_ = options;
  if (w->opt_.segment_max_bytes < 4096) w->opt_.segment_max_bytes = 4096;
  if (w->opt_.buffer_bytes < 4096) w->opt_.buffer_bytes = 4096;
  if (w->opt_.buffer_count < 2) w->opt_.buffer_count = 2;
  std::error_code ec;
  if (std::filesystem::exists(run_dir, ec) && !std::filesystem::is_empty(run_dir, ec)) {
    error = run_dir.string() + ": run directory exists and is not empty";
    return nullptr;
  }
  std::filesystem::create_directories(run_dir, ec);
  if (ec) {
    error = run_dir.string() + ": cannot create: " + ec.message();
    return nullptr;
  }
  if (run_dir.has_parent_path()) fsync_dir(run_dir.parent_path());
  Manifest& m = w->manifest_;
  m = manifest;
  m.format_version = kFormatVersion;
  if (m.software_version.empty()) m.software_version = kVersion;
  if (m.host_name.empty()) m.host_name = local_host_name();
  if (m.start_unix.ns() == 0) m.start_unix = unix_now();
  if (m.start_host.ns() == 0) m.start_host = host_now();
  if (m.run_name.empty()) m.run_name = run_dir.filename().string();
  m.interrupted = true;
  m.stop_reason.clear();
  m.segments.clear();
  m.segments.reserve(4096);  // rotation does not reallocate in any realistic run
  if (!write_manifest(run_dir, m, error)) return nullptr;

  const size_t n = w->opt_.buffer_count;
  w->batches_.resize(n);
  for (auto& b : w->batches_) b.data.resize(w->opt_.buffer_bytes);
  w->queue_.assign(n, 0);
  w->free_.reserve(n);
  for (size_t i = 1; i < n; ++i) w->free_.push_back(i);
  w->cur_ = 0;
  w->last_sync_request_ = host_now();
  if (!w->open_segment(error)) return nullptr;
  w->io_ = std::thread([p = w.get()] { p->io_loop(); });
  w->created_ = true;
  return w;
}

RunWriter::~RunWriter() {
  if (created_ && !closed_) close("destroyed");
  if (io_.joinable()) {
    {
      std::lock_guard lk(mu_);
      stop_ = true;
    }
    cv_io_.notify_all();
    io_.join();
  }
  if (fd_ >= 0 && !created_) ::close(fd_);
}

WriterState RunWriter::state() const {
  if (closed_) return WriterState::Closed;
  return failed() ? WriterState::Failed : WriterState::Open;
}

WriterCounters RunWriter::counters() const {
  WriterCounters c;
  c.records = written_records_.load(std::memory_order_relaxed);
  c.bytes = written_bytes_.load(std::memory_order_relaxed);
  c.dropped_records = dropped_.load(std::memory_order_relaxed);
  c.syncs = syncs_.load(std::memory_order_relaxed);
  c.max_sync_ns = max_sync_ns_.load(std::memory_order_relaxed);
  c.segments = segments_opened_;
  const uint64_t lost = lost_.load(std::memory_order_relaxed);
  c.buffered_records = appended_ > c.records + lost ? appended_ - c.records - lost : 0;
  return c;
}

// ---- appender side --------------------------------------------------------------------------------

void RunWriter::reset_current() {
  Batch& b = batches_[cur_];
  b.len = 0;
  b.records_start = 0;
  b.records = 0;
  b.fd = fd_;
  b.segment = static_cast<uint32_t>(segments_opened_ - 1);
  b.sync = false;
  b.close_fd = false;
}

bool RunWriter::open_segment(std::string& error) {
  const auto path = dir_ / segment_file_name(seg_index_);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = path.string() + ": open: " + errno_text(errno);
    return false;
  }
  fsync_dir(dir_);
  fd_ = fd;
  {
    std::lock_guard lk(mu_);
    manifest_.segments.push_back({segment_file_name(seg_index_), 0, 0});
  }
  ++segments_opened_;
  reset_current();
  Batch& b = batches_[cur_];
  SegmentHeader sh;
  sh.format_version = kFormatVersion;
  sh.segment_index = seg_index_;
  sh.created_unix_ns = unix_now().ns();
  encode_segment_header(sh, std::span(b.data).first(kSegmentHeaderSize));
  b.len = kSegmentHeaderSize;
  b.records_start = kSegmentHeaderSize;
  seg_bytes_ = kSegmentHeaderSize;
  seg_records_ = 0;
  return true;
}

void RunWriter::submit(bool sync, bool close_fd) {
  Batch& b = batches_[cur_];
  b.sync = sync || close_fd;
  b.close_fd = close_fd;
  if (b.sync) {
    unsynced_ = false;
    last_sync_request_ = host_now();
  } else {
    unsynced_ = true;
  }
  std::unique_lock lk(mu_);
  queue_[(q_head_ + q_len_) % queue_.size()] = cur_;
  ++q_len_;
  ++submitted_;
  cv_io_.notify_one();
  cv_done_.wait(lk, [&] { return !free_.empty(); });
  cur_ = free_.back();
  free_.pop_back();
  lk.unlock();
  reset_current();
}

void RunWriter::wait_idle() {
  std::unique_lock lk(mu_);
  cv_done_.wait(lk, [&] { return completed_ == submitted_; });
}

bool RunWriter::append(const RecordHeader& header, std::span<const std::byte> payload) {
  if (closed_ || failed() || payload.size() > kMaxPayload) {
    add(dropped_, 1);
    return false;
  }
  const size_t size = encoded_size(payload.size());
  if (seg_records_ > 0 && (seg_bytes_ + size > opt_.segment_max_bytes ||
                           header.host_time - seg_first_host_ >= opt_.segment_max_duration)) {
    submit(true, true);  // the I/O thread syncs and closes the finished segment
    fd_ = -1;
    ++seg_index_;
    std::string err;
    if (!open_segment(err)) {
      wait_idle();
      if (!failed()) {
        error_ = err;
        failed_.store(true, std::memory_order_release);
      }
      add(dropped_, 1);
      return false;
    }
  }
  if (seg_records_ == 0) seg_first_host_ = header.host_time;
  Batch* b = &batches_[cur_];
  if (size > b->data.size()) {
    if (!append_large(header, payload)) return false;
  } else {
    if (b->len + size > b->data.size()) {
      submit(false, false);
      b = &batches_[cur_];
    }
    encode_record(header, payload, std::span(b->data).subspan(b->len, size));
    b->len += size;
    ++b->records;
  }
  ++appended_;
  seg_bytes_ += size;
  ++seg_records_;
  // Reading the clock costs ~100 ns on a VM (kvm-clock), as much as encoding a small record, so
  // the interval is checked every kClockEvery appends; at low rates poll() does it.
  if (opt_.fdatasync_interval.ns() == 0) {
    submit(true, false);
  } else if (opt_.fdatasync_interval.ns() > 0 && (appended_ % kClockEvery) == 0 &&
             host_now() - last_sync_request_ >= opt_.fdatasync_interval) {
    submit(true, false);
  }
  return true;
}

bool RunWriter::append_large(const RecordHeader& header, std::span<const std::byte> payload) {
  // Larger than a whole batch: write what is batched, wait for the I/O thread to be idle, then
  // send header, payload and CRC from where they are (the I/O thread is not touching the fd).
  submit(false, false);
  wait_idle();
  if (failed()) {
    add(dropped_, 1);
    return false;
  }
  std::unique_lock lk(mu_);  // orders io_* state with the I/O thread
  std::byte head[kHeaderSize];
  encode_header(header, static_cast<uint32_t>(payload.size()), std::span<std::byte, kHeaderSize>(head));
  const uint32_t crc = crc32c(payload, crc32c(head));
  const size_t size = encoded_size(payload.size());
  iovec iov[3] = {{head, kHeaderSize},
                  {const_cast<std::byte*>(payload.data()), payload.size()},
                  {const_cast<uint32_t*>(&crc), kCrcSize}};
  if (io_fd_ != fd_) {  // first write to this segment
    io_fd_ = fd_;
    io_seg_written_ = 0;
  }
  size_t done = 0;
  while (done < size) {
    size_t skip = done;
    int first = 0;
    for (; first < 3 && skip >= iov[first].iov_len; ++first) skip -= iov[first].iov_len;
    iovec cur[3];
    int cnt = 0;
    for (int i = first; i < 3; ++i) cur[cnt++] = iov[i];
    cur[0].iov_base = static_cast<char*>(cur[0].iov_base) + skip;
    cur[0].iov_len -= skip;
    const ssize_t n = ::writev(fd_, cur, cnt);
    if (n > 0) {
      done += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    const int err = n == 0 ? ENOSPC : errno;
    std::string what = "write";
    if (::ftruncate(fd_, static_cast<off_t>(io_seg_written_)) != 0) what += " (and ftruncate failed: " + errno_text(errno) + ")";
    lk.unlock();
    io_fail(static_cast<uint32_t>(segments_opened_ - 1), what, err);
    add(dropped_, 1);
    return false;
  }
  io_seg_written_ += size;
  add(written_bytes_, size);
  add(written_records_, 1);
  auto& info = manifest_.segments[segments_opened_ - 1];
  info.records += 1;
  info.bytes = io_seg_written_;
  unsynced_ = true;
  return true;
}

bool RunWriter::poll(HostTime now) {
  if (closed_ || failed()) return false;
  if (opt_.fdatasync_interval.ns() >= 0 && now - last_sync_request_ >= opt_.fdatasync_interval) {
    if (batches_[cur_].len > 0 || unsynced_) submit(true, false);
    else last_sync_request_ = now;
  }
  return true;
}

bool RunWriter::flush() {
  if (closed_ || failed()) return false;
  submit(true, false);
  wait_idle();
  return !failed();
}

bool RunWriter::close(std::string_view reason) {
  if (closed_) return error_.empty();
  if (io_.joinable()) {
    if (fd_ >= 0) submit(true, true);
    fd_ = -1;
    {
      std::lock_guard lk(mu_);
      stop_ = true;
    }
    cv_io_.notify_all();
    io_.join();
  }
  const bool ok = !failed();
  manifest_.stop_unix = unix_now();
  manifest_.stop_host = host_now();
  manifest_.interrupted = !ok;
  manifest_.stop_reason = ok ? std::string(reason) : error_;
  std::string err;
  if (!write_manifest(dir_, manifest_, err)) {
    if (error_.empty()) error_ = err;
    else error_ += "; " + err;
  }
  closed_ = true;
  return error_.empty();
}

// ---- I/O thread ----------------------------------------------------------------------------------

void RunWriter::io_fail(uint32_t segment, const std::string& what, int err) {
  std::lock_guard lk(mu_);
  if (failed_.load(std::memory_order_relaxed)) return;
  const std::string file = segment < manifest_.segments.size() ? manifest_.segments[segment].file : "segment";
  error_ = (dir_ / file).string() + ": " + what + ": " + errno_text(err);
  failed_.store(true, std::memory_order_release);
}

void RunWriter::io_loop() {
  std::unique_lock lk(mu_);
  while (true) {
    cv_io_.wait(lk, [&] { return q_len_ > 0 || stop_; });
    if (q_len_ == 0 && stop_) return;
    const size_t idx = queue_[q_head_];
    q_head_ = (q_head_ + 1) % queue_.size();
    --q_len_;
    lk.unlock();
    io_process(batches_[idx]);
    lk.lock();
    free_.push_back(idx);
    ++completed_;
    cv_done_.notify_all();
  }
}

void RunWriter::io_process(Batch& b) {
  if (b.fd != io_fd_) {
    io_fd_ = b.fd;
    io_seg_written_ = 0;
  }
  uint64_t whole = b.records;
  size_t keep = b.len;
  if (failed()) {
    add(lost_, b.records);
    add(dropped_, b.records);
  } else if (b.fd >= 0 && b.len > 0) {
    size_t done = 0;
    int err = 0;
    std::string what;
    while (done < b.len) {
      const ssize_t n = ::write(b.fd, b.data.data() + done, b.len - done);
      if (n > 0) {
        done += static_cast<size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      err = n == 0 ? ENOSPC : errno;
      // Keep the file valid to the last whole record: the last record boundary <= done.
      keep = done >= b.records_start ? b.records_start : 0;
      whole = 0;
      if (keep == b.records_start) {
        while (keep + kHeaderSize <= done) {
          uint32_t len;
          std::memcpy(&len, b.data.data() + keep + 12, 4);
          if (keep + encoded_size(len) > done) break;
          keep += encoded_size(len);
          ++whole;
        }
      }
      // A partial segment header (keep == 0) leaves an empty file, which readers accept.
      what = "write";
      if (::ftruncate(b.fd, static_cast<off_t>(io_seg_written_ + keep)) != 0)
        what += " (and ftruncate failed: " + errno_text(errno) + ")";
      ::fdatasync(b.fd);
      break;
    }
    io_seg_written_ += keep;
    // Counters first, then the failure flag: whoever sees Failed sees final counts.
    add(written_records_, whole);
    add(written_bytes_, keep);
    add(lost_, b.records - whole);
    add(dropped_, b.records - whole);
    {
      std::lock_guard lk(mu_);
      auto& info = manifest_.segments[b.segment];
      info.records += whole;
      info.bytes = io_seg_written_;
    }
    if (err != 0) io_fail(b.segment, what, err);
  }
  if (b.sync && b.fd >= 0 && !failed()) {
    const HostTime t0 = host_now();
    if (::fdatasync(b.fd) != 0) {
      io_fail(b.segment, "fdatasync", errno);
    } else {
      const int64_t dt = (host_now() - t0).ns();
      add(syncs_, 1);
      if (dt > max_sync_ns_.load(std::memory_order_relaxed)) max_sync_ns_.store(dt, std::memory_order_relaxed);
    }
  }
  if (b.close_fd && b.fd >= 0) {
    ::close(b.fd);
    io_fd_ = -1;
  }
}

}  // namespace trolley::log
