#include "daq/log/reader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace trolley::log {

void ReadStats::add(const ReadStats& o) {
  good_records += o.good_records;
  corrupt_spans += o.corrupt_spans;
  corrupt_bytes += o.corrupt_bytes;
  truncated_tail_bytes += o.truncated_tail_bytes;
  truncated_segments += o.truncated_segments;
  segments += o.segments;
  bad_segment_headers += o.bad_segment_headers;
  unknown_types += o.unknown_types;
  newer_format_segments += o.newer_format_segments;
  missing_segments += o.missing_segments;
  unreadable_segments += o.unreadable_segments;
}

// ---- SegmentParser ----------------------------------------------------------------------------

SegmentParser::SegmentParser(std::span<const std::byte> data, bool expect_header, uint32_t segment_index)
    : data_(data), segment_(segment_index) {
  stats_.segments = 1;
  header_.segment_index = segment_index;
  if (!expect_header || data.empty()) return;
  switch (decode_segment_header(data, header_)) {
    case SegmentHeaderStatus::Ok:
      pos_ = header_.header_size;
      if (header_.format_version > kFormatVersion) ++stats_.newer_format_segments;
      return;
    case SegmentHeaderStatus::TooShort: {
      // A file cut while its header was being written: a truncated tail if what is there is a
      // prefix of a header's magic, damage otherwise.
      uint32_t magic = kSegmentMagic;
      const size_t n = std::min<size_t>(data.size(), 4);
      if (std::memcmp(data.data(), &magic, n) == 0) {
        stats_.truncated_tail_bytes += data.size();
        ++stats_.truncated_segments;
        issue({ReadIssue::Kind::TruncatedTail, segment_, 0, data.size(), "segment header cut short"});
        pos_ = data.size();
        return;
      }
      break;
    }
    default: break;
  }
  ++stats_.bad_segment_headers;
  issue({ReadIssue::Kind::BadSegmentHeader, segment_, 0, std::min<uint64_t>(data.size(), kSegmentHeaderSize),
         "segment header missing or damaged"});
  header_ = SegmentHeader{};
  header_.segment_index = segment_index;
  pos_ = 0;  // resynchronise on the first record
}

void SegmentParser::issue(ReadIssue i) {
  if (issues_.size() < kMaxIssues) issues_.push_back(std::move(i));
}

void SegmentParser::corrupt(uint64_t from, uint64_t to, const char* why) {
  stats_.corrupt_bytes += to - from;
  if (stats_.corrupt_spans > 0 && last_corrupt_end_ == from) {  // adjacent: one span
    if (!issues_.empty() && issues_.back().kind == ReadIssue::Kind::Corrupt &&
        issues_.back().offset + issues_.back().bytes == from)
      issues_.back().bytes += to - from;
    last_corrupt_end_ = to;
    return;
  }
  ++stats_.corrupt_spans;
  last_corrupt_end_ = to;
  issue({ReadIssue::Kind::Corrupt, segment_, from, to - from, why});
}

size_t SegmentParser::find_next_record(size_t from) const {
  static constexpr uint32_t kSync = kSyncMarker;
  const std::byte* base = data_.data();
  const size_t size = data_.size();
  while (from + 4 <= size) {
    const void* hit = ::memmem(base + from, size - from, &kSync, 4);
    if (!hit) break;
    const size_t at = static_cast<size_t>(static_cast<const std::byte*>(hit) - base);
    RecordHeader h;
    std::span<const std::byte> pl;
    size_t used = 0;
    const auto st = decode_record(data_.subspan(at), h, pl, used);
    if (st == DecodeStatus::Ok || st == DecodeStatus::NeedMore) return at;
    from = at + 1;
  }
  return size;
}

bool SegmentParser::next(RecordView& out) {
  const size_t size = data_.size();
  while (pos_ < size) {
    RecordHeader h;
    std::span<const std::byte> pl;
    size_t used = 0;
    const auto st = decode_record(data_.subspan(pos_), h, pl, used);
    if (st == DecodeStatus::Ok) {
      out.header = h;
      out.payload = pl;
      out.segment = segment_;
      out.offset = pos_;
      pos_ += used;
      ++stats_.good_records;
      if (type_name(h.type) == "unknown") ++stats_.unknown_types;
      return true;
    }
    const size_t nxt = find_next_record(pos_ + 1);
    if (st == DecodeStatus::NeedMore && nxt == size) {
      stats_.truncated_tail_bytes += size - pos_;
      ++stats_.truncated_segments;
      issue({ReadIssue::Kind::TruncatedTail, segment_, pos_, size - pos_, "incomplete record at end"});
      pos_ = size;
      return false;
    }
    const char* why = st == DecodeStatus::BadCrc      ? "CRC mismatch"
                      : st == DecodeStatus::BadLength ? "impossible payload length"
                      : st == DecodeStatus::BadSync   ? "no sync marker"
                                                      : "record overruns the next valid record";
    corrupt(pos_, nxt, why);
    pos_ = nxt;
  }
  return false;
}

ReadStats scan_segment(std::span<const std::byte> data, bool expect_header) {
  SegmentParser p(data, expect_header);
  RecordView v;
  while (p.next(v)) {
  }
  return p.stats();
}

// ---- RunReader --------------------------------------------------------------------------------

bool RunReader::open(const std::filesystem::path& run_dir, std::string& error) {
  dir_ = run_dir;
  std::error_code ec;
  if (!std::filesystem::is_directory(run_dir, ec)) {
    error = run_dir.string() + ": not a directory";
    return false;
  }
  manifest_ok_ = read_manifest(run_dir, manifest_, manifest_error_);
  std::vector<std::pair<uint32_t, std::filesystem::path>> segs;
  for (std::filesystem::directory_iterator it(run_dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (auto idx = parse_segment_file_name(it->path().filename().string())) segs.emplace_back(*idx, it->path());
  }
  if (ec) {
    error = run_dir.string() + ": cannot list: " + ec.message();
    return false;
  }
  std::sort(segs.begin(), segs.end());
  uint32_t expect = 0;
  for (const auto& [idx, path] : segs) {
    for (; expect < idx; ++expect) {
      ++done_.missing_segments;
      issues_.push_back({ReadIssue::Kind::MissingSegment, expect, 0, 0, segment_file_name(expect) + " missing"});
    }
    expect = idx + 1;
    indices_.push_back(idx);
    files_.push_back(path);
  }
  if (manifest_ok_) {
    // Segments the manifest lists (a closed run) must all be there.
    for (size_t i = 0; i < manifest_.segments.size(); ++i) {
      const auto idx = parse_segment_file_name(manifest_.segments[i].file);
      if (idx && !std::binary_search(indices_.begin(), indices_.end(), *idx) && *idx >= expect) {
        ++done_.missing_segments;
        issues_.push_back({ReadIssue::Kind::MissingSegment, *idx, 0, 0, manifest_.segments[i].file + " missing"});
      }
    }
  }
  current_ = 0;
  if (!files_.empty()) open_segment(0);
  return true;
}

bool RunReader::open_segment(size_t i) {
  buf_.clear();
  bool ok = false;
  const int fd = ::open(files_[i].c_str(), O_RDONLY | O_CLOEXEC);
  struct stat st {};
  if (fd >= 0 && ::fstat(fd, &st) == 0) {
    buf_.resize(static_cast<size_t>(st.st_size));
    size_t done = 0;
    ok = true;
    while (done < buf_.size()) {
      const ssize_t n = ::read(fd, buf_.data() + done, buf_.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        ok = false;
        break;
      }
      if (n == 0) break;  // shrank while reading
      done += static_cast<size_t>(n);
    }
    buf_.resize(done);
  }
  const int err = errno;
  if (fd >= 0) ::close(fd);
  if (!ok) {
    ++done_.unreadable_segments;
    issues_.push_back({ReadIssue::Kind::Unreadable, indices_[i], 0, 0,
                       files_[i].string() + ": " + std::strerror(err)});
    buf_.clear();
  }
  parser_ = std::make_unique<SegmentParser>(std::span<const std::byte>(buf_), ok, indices_[i]);
  return ok;
}

bool RunReader::next(RecordView& out) {
  while (parser_) {
    if (parser_->next(out)) return true;
    done_.add(parser_->stats());
    issues_.insert(issues_.end(), parser_->issues().begin(), parser_->issues().end());
    parser_.reset();
    if (++current_ < files_.size()) open_segment(current_);
  }
  return false;
}

ReadStats RunReader::stats() const {
  ReadStats s = done_;
  if (parser_) s.add(parser_->stats());
  return s;
}

std::vector<ReadIssue> RunReader::issues() const {
  std::vector<ReadIssue> all = issues_;
  if (parser_) all.insert(all.end(), parser_->issues().begin(), parser_->issues().end());
  return all;
}

}  // namespace trolley::log
