#pragma once
// Reading logs back: SegmentParser for one segment's bytes (also the fuzz target's entry point),
// RunReader for a run directory (manifest + segments in index order).
//
// Robustness contract (docs/log-format.md, "Reading"): every record's CRC is verified; after any
// damage (bad sync marker, impossible length, CRC mismatch) the parser resynchronises on the next
// sync marker from which a whole valid record decodes; bytes skipped that way form one corrupt
// span; an incomplete record at the very end of a segment (no valid record after it) is a
// truncated tail, reported, never misread. Every step advances by at least one byte, so any input
// terminates; nothing is read outside the buffer.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "daq/log/manifest.hpp"
#include "daq/log/records.hpp"
#include "daq/log/segment.hpp"

namespace trolley::log {

struct ReadStats {
  uint64_t good_records = 0;
  uint64_t corrupt_spans = 0;        ///< maximal runs of bytes that did not decode
  uint64_t corrupt_bytes = 0;
  uint64_t truncated_tail_bytes = 0; ///< incomplete record(s) at the end of segments
  uint64_t truncated_segments = 0;   ///< segments that ended in a truncated tail
  uint64_t segments = 0;             ///< segment files (buffers) read
  uint64_t bad_segment_headers = 0;  ///< segments whose 32-byte header was missing or damaged
  uint64_t unknown_types = 0;        ///< good records whose type this build does not know
  uint64_t newer_format_segments = 0;  ///< segment format_version > kFormatVersion
  uint64_t missing_segments = 0;     ///< segment numbers absent from the directory
  uint64_t unreadable_segments = 0;  ///< segment files that could not be read

  /// True when nothing at all was damaged or missing.
  bool clean() const {
    return corrupt_spans == 0 && truncated_tail_bytes == 0 && bad_segment_headers == 0 &&
           missing_segments == 0 && unreadable_segments == 0;
  }
  void add(const ReadStats& o);
};

/// One damaged region, for reports (`trolley-log info/verify`).
struct ReadIssue {
  enum class Kind { Corrupt, TruncatedTail, BadSegmentHeader, MissingSegment, Unreadable } kind;
  uint32_t segment = 0;
  uint64_t offset = 0;   ///< byte offset in the segment file
  uint64_t bytes = 0;
  std::string text;
};

/// One record as read; `payload` points into the reader's buffer and is valid until the next
/// call of next() on the same reader.
struct RecordView {
  RecordHeader header;
  std::span<const std::byte> payload;
  uint32_t segment = 0;  ///< segment index
  uint64_t offset = 0;   ///< byte offset of the record's sync marker in the segment file
};

/// Parses one segment held in memory. `expect_header`: the buffer starts with a segment header
/// (a file); false for a bare stream of records.
class SegmentParser {
 public:
  explicit SegmentParser(std::span<const std::byte> data, bool expect_header = true, uint32_t segment_index = 0);
  /// Next good record, or false at the end of the buffer.
  bool next(RecordView& out);
  const ReadStats& stats() const { return stats_; }
  const SegmentHeader& header() const { return header_; }
  /// Issues found so far (at most kMaxIssues are kept; counts in stats() are complete).
  const std::vector<ReadIssue>& issues() const { return issues_; }
  static constexpr size_t kMaxIssues = 1000;

 private:
  void corrupt(uint64_t from, uint64_t to, const char* why);
  void issue(ReadIssue i);
  /// Offset of the next position >= from where a valid record decodes, or data_.size().
  size_t find_next_record(size_t from) const;

  std::span<const std::byte> data_;
  size_t pos_ = 0;
  uint64_t last_corrupt_end_ = 0;
  uint32_t segment_ = 0;
  SegmentHeader header_;
  ReadStats stats_;
  std::vector<ReadIssue> issues_;
};

/// Reads a run directory record by record, segment after segment (by index). Damage is counted
/// and reading continues; a missing segment number is reported as an issue.
class RunReader {
 public:
  /// False with `error` when `run_dir` is not a readable directory. A missing or invalid
  /// manifest is not fatal (manifest_ok() == false, manifest_error() says why).
  bool open(const std::filesystem::path& run_dir, std::string& error);

  bool next(RecordView& out);

  bool manifest_ok() const { return manifest_ok_; }
  const std::string& manifest_error() const { return manifest_error_; }
  const Manifest& manifest() const { return manifest_; }
  /// Totals over the segments read so far (complete after next() returned false).
  ReadStats stats() const;
  std::vector<ReadIssue> issues() const;
  const std::vector<std::filesystem::path>& segment_files() const { return files_; }

 private:
  bool open_segment(size_t i);

  std::filesystem::path dir_;
  Manifest manifest_;
  bool manifest_ok_ = false;
  std::string manifest_error_;
  std::vector<std::filesystem::path> files_;
  std::vector<uint32_t> indices_;
  size_t current_ = 0;
  std::vector<std::byte> buf_;
  std::unique_ptr<SegmentParser> parser_;
  ReadStats done_;
  std::vector<ReadIssue> issues_;
};

/// Convenience: parses a segment image in memory and returns the totals (used by the fuzzer).
ReadStats scan_segment(std::span<const std::byte> data, bool expect_header = true);

}  // namespace trolley::log
