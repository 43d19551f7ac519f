#pragma once
// RunWriter: writes one run directory — manifest.json plus segment-NNNNNN.trl files (see
// segment.hpp and docs/log-format.md).
//
//   * Records are encoded into one buffer allocated at create() and sent with few large write()
//     calls; nothing allocates per record (records larger than the buffer go out with writev).
//   * Durability: at least every `fdatasync_interval` (checked on append() and poll()) the buffer
//     is written and fdatasync()ed, so after a power cut or SIGKILL every record appended more
//     than one interval (plus scheduling delay) earlier is on disk. Call poll() regularly when
//     records may stop arriving (the Recorder does).
//   * Rotation: a new segment starts before a record that would make the current one exceed
//     `segment_max_bytes`, or whose host time is `segment_max_duration` or more after the first
//     record of the segment (record time, not wall time, so simulated runs rotate the same way).
//   * ENOSPC / EFBIG / EIO on write: the current segment is truncated back to its last whole
//     record, recording stops (state() == Failed, error() says why, every later append() returns
//     false and is counted in dropped_records), nothing crashes; close() still records the
//     reason in the manifest if the disk allows. The process using a writer must ignore SIGXFSZ
//     (signal(SIGXFSZ, SIG_IGN)) so that exceeding RLIMIT_FSIZE is an EFBIG error, not a kill.
//
// Not thread-safe: one thread (the Recorder, or the simulator) owns a writer.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "daq/log/manifest.hpp"
#include "daq/log/records.hpp"

namespace trolley::log {

struct WriterOptions {
  uint64_t segment_max_bytes = 64ull << 20;              ///< incl. segment header; >= 4 KiB
  Duration segment_max_duration = Duration::from_s(600);  ///< by record host time
  /// Write + fdatasync at least this often. Zero: after every append (slow, for tests);
  /// negative: never fdatasync before close (write() still happens when the buffer fills).
  Duration fdatasync_interval = Duration::from_ms(100);
  size_t buffer_bytes = 1u << 20;  ///< write batch size; allocated once
};

enum class WriterState { Open, Failed, Closed };

struct WriterCounters {
  uint64_t records = 0;          ///< records handed to the kernel (written)
  uint64_t bytes = 0;            ///< bytes written to segment files (incl. segment headers)
  uint64_t buffered_records = 0; ///< appended, not yet written
  uint64_t segments = 0;         ///< segment files opened
  uint64_t syncs = 0;            ///< fdatasync calls
  int64_t max_sync_ns = 0;       ///< longest fdatasync
  uint64_t dropped_records = 0;  ///< append() calls refused after a failure or on bad input
};

class RunWriter {
 public:
  /// Creates `run_dir` (which must not exist or be empty), writes manifest.json (with
  /// format_version, software_version, host_name and start times filled in when left empty,
  /// interrupted = true) and opens segment 0. Null with `error` ("path: reason") on failure.
  static std::unique_ptr<RunWriter> create(const std::filesystem::path& run_dir, const Manifest& manifest,
                                           const WriterOptions& options, std::string& error);
  ~RunWriter();  ///< close("destroyed") if still open
  RunWriter(const RunWriter&) = delete;
  RunWriter& operator=(const RunWriter&) = delete;

  /// Appends one record (header.payload_len is taken from payload.size()). False when the writer
  /// has failed or is closed, or the payload exceeds kMaxPayload (counted as dropped).
  bool append(const RecordHeader& header, std::span<const std::byte> payload);
  /// Writes and fdatasyncs when the interval has elapsed since the last sync. False once failed.
  bool poll(HostTime now);
  bool poll() { return poll(host_now()); }
  /// Writes everything buffered and fdatasyncs now.
  bool flush();
  /// Flushes, closes the segment and rewrites manifest.json with stop times, segments and
  /// interrupted = (state was Failed). `reason` goes into stop_reason unless a failure did.
  /// Returns false if anything (including the earlier failure) went wrong; error() says what.
  bool close(std::string_view reason = "closed");

  WriterState state() const { return state_; }
  const std::string& error() const { return error_; }
  const WriterCounters& counters() const { return counters_; }
  const std::filesystem::path& run_dir() const { return dir_; }
  /// The manifest that close() will write (sources/extras may be amended while running).
  Manifest& manifest() { return manifest_; }

 private:
  RunWriter() = default;
  bool open_segment(std::string& error);
  bool finish_segment();
  bool write_buffer();
  bool sync();
  void fail(const std::string& what, int err);

  std::filesystem::path dir_;
  Manifest manifest_;
  WriterOptions opt_;
  WriterState state_ = WriterState::Open;
  bool created_ = false;
  std::string error_;
  WriterCounters counters_;

  int fd_ = -1;
  uint32_t seg_index_ = 0;
  uint64_t seg_bytes_ = 0;       ///< file bytes incl. buffered
  uint64_t seg_records_ = 0;
  uint64_t seg_written_ = 0;     ///< bytes of this segment handed to the kernel (whole records)
  HostTime seg_first_host_;
  std::vector<std::byte> buf_;   ///< capacity fixed at create()
  size_t buf_len_ = 0;
  size_t buf_records_start_ = 0; ///< offset of the first record in buf_ (after a segment header)
  uint64_t buf_records_ = 0;
  bool dirty_ = false;           ///< written since the last fdatasync
  HostTime last_sync_;
};

}  // namespace trolley::log
