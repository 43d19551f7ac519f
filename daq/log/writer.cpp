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
}  // namespace

std::unique_ptr<RunWriter> RunWriter::create(const std::filesystem::path& run_dir, const Manifest& manifest,
                                             const WriterOptions& options, std::string& error) {
  std::unique_ptr<RunWriter> w(new RunWriter());
  w->dir_ = run_dir;
  w->opt_ = options;
  if (w->opt_.segment_max_bytes < 4096) w->opt_.segment_max_bytes = 4096;
  if (w->opt_.buffer_bytes < 4096) w->opt_.buffer_bytes = 4096;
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
  if (!write_manifest(run_dir, m, error)) return nullptr;
  w->buf_.resize(w->opt_.buffer_bytes);
  w->last_sync_ = host_now();
  if (!w->open_segment(error)) return nullptr;
  w->created_ = true;
  return w;
}

RunWriter::~RunWriter() {
  if (created_ && state_ != WriterState::Closed) close("destroyed");
}

void RunWriter::fail(const std::string& what, int err) {
  if (state_ == WriterState::Failed) return;
  state_ = WriterState::Failed;
  error_ = (dir_ / segment_file_name(seg_index_)).string() + ": " + what + ": " + errno_text(err);
}

bool RunWriter::open_segment(std::string& error) {
  const auto path = dir_ / segment_file_name(seg_index_);
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    error = path.string() + ": open: " + errno_text(errno);
    return false;
  }
  fsync_dir(dir_);
  SegmentHeader sh;
  sh.format_version = kFormatVersion;
  sh.segment_index = seg_index_;
  sh.created_unix_ns = unix_now().ns();
  encode_segment_header(sh, std::span(buf_).first(kSegmentHeaderSize));
  buf_len_ = kSegmentHeaderSize;
  buf_records_start_ = kSegmentHeaderSize;
  buf_records_ = 0;
  seg_bytes_ = kSegmentHeaderSize;
  seg_records_ = 0;
  seg_written_ = 0;
  ++counters_.segments;
  manifest_.segments.push_back({segment_file_name(seg_index_), 0, 0});
  return true;
}

bool RunWriter::write_buffer() {
  if (buf_len_ == 0) return state_ == WriterState::Open;
  size_t done = 0;
  while (done < buf_len_) {
    const ssize_t n = ::write(fd_, buf_.data() + done, buf_len_ - done);
    if (n > 0) {
      done += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    const int err = n == 0 ? ENOSPC : errno;
    // Keep the file valid to the last whole record: find the last record boundary <= done.
    size_t keep = done >= buf_records_start_ ? buf_records_start_ : 0;
    uint64_t whole = 0;
    if (keep == buf_records_start_) {
      while (keep + kHeaderSize <= done) {
        uint32_t len;
        std::memcpy(&len, buf_.data() + keep + 12, 4);
        if (keep + encoded_size(len) > done) break;
        keep += encoded_size(len);
        ++whole;
      }
    }
    // A partial segment header (keep == 0) leaves an empty file, which readers accept.
    if (::ftruncate(fd_, static_cast<off_t>(seg_written_ + keep)) != 0) {
      // The reader still copes with a torn tail; note it in the error.
      fail("write (and ftruncate failed: " + errno_text(errno) + ")", err);
    } else {
      fail("write", err);
    }
    counters_.records += whole;
    counters_.bytes += keep;
    seg_written_ += keep;
    counters_.dropped_records += buf_records_ - whole;
    seg_records_ -= (buf_records_ - whole);
    counters_.buffered_records = 0;
    buf_len_ = 0;
    buf_records_ = 0;
    buf_records_start_ = 0;
    ::fdatasync(fd_);
    return false;
  }
  counters_.records += buf_records_;
  counters_.bytes += buf_len_;
  seg_written_ += buf_len_;
  counters_.buffered_records = 0;
  buf_len_ = 0;
  buf_records_ = 0;
  buf_records_start_ = 0;
  dirty_ = true;
  return true;
}

bool RunWriter::sync() {
  if (!write_buffer()) return false;
  if (dirty_) {
    const HostTime t0 = host_now();
    if (::fdatasync(fd_) != 0) {
      fail("fdatasync", errno);
      return false;
    }
    const HostTime t1 = host_now();
    ++counters_.syncs;
    if ((t1 - t0).ns() > counters_.max_sync_ns) counters_.max_sync_ns = (t1 - t0).ns();
    dirty_ = false;
    last_sync_ = t1;
  } else {
    last_sync_ = host_now();
  }
  return true;
}

bool RunWriter::finish_segment() {
  if (fd_ < 0) return state_ == WriterState::Open;
  const bool ok = sync();
  auto& info = manifest_.segments.back();
  info.records = seg_records_;
  info.bytes = seg_written_;
  ::close(fd_);
  fd_ = -1;
  return ok;
}

bool RunWriter::append(const RecordHeader& header, std::span<const std::byte> payload) {
  if (state_ != WriterState::Open || payload.size() > kMaxPayload) {
    ++counters_.dropped_records;
    return false;
  }
  const size_t size = encoded_size(payload.size());
  if (seg_records_ > 0 && (seg_bytes_ + size > opt_.segment_max_bytes ||
                           header.host_time - seg_first_host_ >= opt_.segment_max_duration)) {
    if (!finish_segment()) {
      ++counters_.dropped_records;
      return false;
    }
    ++seg_index_;
    std::string err;
    if (!open_segment(err)) {
      state_ = WriterState::Failed;
      error_ = err;
      ++counters_.dropped_records;
      return false;
    }
  }
  if (seg_records_ == 0) seg_first_host_ = header.host_time;
  if (buf_len_ + size > buf_.size() && !write_buffer()) {
    ++counters_.dropped_records;
    return false;
  }
  if (size <= buf_.size()) {
    encode_record(header, payload, std::span(buf_).subspan(buf_len_, size));
    buf_len_ += size;
    ++buf_records_;
    ++counters_.buffered_records;
  } else {
    // Larger than the whole batch buffer: header, payload and CRC straight from their places.
    std::byte head[kHeaderSize];
    encode_header(header, static_cast<uint32_t>(payload.size()), std::span<std::byte, kHeaderSize>(head));
    const uint32_t crc = crc32c(payload, crc32c(head));
    iovec iov[3] = {{head, kHeaderSize},
                    {const_cast<std::byte*>(payload.data()), payload.size()},
                    {const_cast<uint32_t*>(&crc), kCrcSize}};
    size_t done = 0;
    while (done < size) {
      // Advance the iovecs past what was written.
      size_t skip = done;
      int first = 0;
      iovec cur[3];
      int cnt = 0;
      for (; first < 3; ++first) {
        if (skip < iov[first].iov_len) break;
        skip -= iov[first].iov_len;
      }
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
      if (::ftruncate(fd_, static_cast<off_t>(seg_written_)) != 0) {
        fail("write (and ftruncate failed: " + errno_text(errno) + ")", err);
      } else {
        fail("write", err);
      }
      ++counters_.dropped_records;
      return false;
    }
    seg_written_ += size;
    counters_.bytes += size;
    ++counters_.records;
    dirty_ = true;
  }
  seg_bytes_ += size;
  ++seg_records_;
  if (opt_.fdatasync_interval.ns() >= 0) {
    const HostTime now = opt_.fdatasync_interval.ns() == 0 ? last_sync_ : host_now();
    if (opt_.fdatasync_interval.ns() == 0 || now - last_sync_ >= opt_.fdatasync_interval) return sync();
  }
  return true;
}

bool RunWriter::poll(HostTime now) {
  if (state_ != WriterState::Open) return false;
  if (opt_.fdatasync_interval.ns() >= 0 && now - last_sync_ >= opt_.fdatasync_interval) return sync();
  return true;
}

bool RunWriter::flush() {
  if (state_ != WriterState::Open) return false;
  return sync();
}

bool RunWriter::close(std::string_view reason) {
  if (state_ == WriterState::Closed) return error_.empty();
  const bool was_open = state_ == WriterState::Open;
  bool ok = finish_segment() && was_open;
  manifest_.stop_unix = unix_now();
  manifest_.stop_host = host_now();
  manifest_.interrupted = !ok;
  manifest_.stop_reason = ok ? std::string(reason) : error_;
  std::string err;
  if (!write_manifest(dir_, manifest_, err)) {
    if (error_.empty()) error_ = err;
    else error_ += "; " + err;
    ok = false;
  }
  state_ = WriterState::Closed;
  return ok;
}

}  // namespace trolley::log
