#pragma once
// RunWriter: writes one run directory — manifest.json plus segment-NNNNNN.trl files (see
// segment.hpp and docs/log-format.md).
//
//   * Records are encoded into one of `buffer_count` batch buffers (allocated at create(); nothing
//     allocates per record). A full batch is handed to the writer's own I/O thread, which does the
//     write() and fdatasync() calls, so append() never waits for the disk unless every batch
//     buffer is in flight (then it waits for one: back-pressure, the rings absorb it). Records
//     larger than a batch buffer are written with writev once the I/O thread is idle.
//   * Durability: at least every `fdatasync_interval` (checked on every 32nd append() and on
//     every poll()) the current batch is handed over with a sync request: written, then
//     fdatasync()ed. So after a
//     power cut or SIGKILL every record appended more than one interval (plus the disk's
//     fdatasync time) earlier is on disk. Call poll() regularly when records may stop arriving
//     (the Recorder does).
//   * Rotation: a new segment starts before a record that would make the current one exceed
//     `segment_max_bytes`, or whose host time is `segment_max_duration` or more after the first
//     record of the segment (record time, not wall time, so simulated runs rotate the same way).
//     The finished segment is fdatasync()ed and closed by the I/O thread.
//   * ENOSPC / EFBIG / EIO on write: the current segment is truncated back to its last whole
//     record, recording stops (state() == Failed, error() says why, every later append() returns
//     false and is counted in dropped_records, as are records of batches not yet written),
//     nothing crashes; close() still records the reason in the manifest if the disk allows. The
//     process using a writer must ignore SIGXFSZ (signal(SIGXFSZ, SIG_IGN)) so that exceeding
//     RLIMIT_FSIZE is an EFBIG error, not a kill.
//
// Not thread-safe: one thread (the Recorder, or the simulator) owns a writer and calls every
// member; the I/O thread is internal.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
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
  size_t buffer_bytes = 1u << 20;  ///< write batch size; allocated once per buffer
  size_t buffer_count = 4;         ///< batch buffers (>= 2): one filling, the rest in flight
};

enum class WriterState { Open, Failed, Closed };

struct WriterCounters {
  uint64_t records = 0;          ///< records handed to the kernel (written)
  uint64_t bytes = 0;            ///< bytes written to segment files (incl. segment headers)
  uint64_t buffered_records = 0; ///< appended, not yet written (nor dropped)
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
  /// Writes everything buffered and fdatasyncs now; returns when it is on disk.
  bool flush();
  /// Flushes, closes the segment and rewrites manifest.json with stop times, segments and
  /// interrupted = (state was Failed). `reason` goes into stop_reason unless a failure did.
  /// Returns false if anything (including the earlier failure) went wrong; error() says what.
  bool close(std::string_view reason = "closed");

  WriterState state() const;
  /// Why the writer failed ("" while fine). Valid once state() != Open.
  const std::string& error() const { return error_; }
  WriterCounters counters() const;
  const std::filesystem::path& run_dir() const { return dir_; }
  /// The manifest that close() will write (sources/extras may be amended while running).
  Manifest& manifest() { return manifest_; }

 private:
  /// One batch buffer and what to do with it.
  struct Batch {
    std::vector<std::byte> data;  ///< capacity fixed at create()
    size_t len = 0;
    size_t records_start = 0;     ///< offset of the first record (after a segment header)
    uint64_t records = 0;
    int fd = -1;
    uint32_t segment = 0;         ///< index into manifest_.segments
    bool sync = false;            ///< fdatasync after writing
    bool close_fd = false;        ///< last batch of its segment: fdatasync and close after
  };

  RunWriter() = default;
  bool open_segment(std::string& error);
  void reset_current();
  /// Hands the current batch to the I/O thread and takes a free one (waits if none is free).
  void submit(bool sync, bool close_fd);
  /// Waits until the I/O thread has finished every submitted batch.
  void wait_idle();
  bool append_large(const RecordHeader& header, std::span<const std::byte> payload);
  void io_loop();
  void io_process(Batch& b);
  void io_fail(uint32_t segment, const std::string& what, int err);
  bool failed() const { return failed_.load(std::memory_order_acquire); }

  std::filesystem::path dir_;
  Manifest manifest_;            ///< segments[] guarded by mu_ while the I/O thread runs
  WriterOptions opt_;
  bool created_ = false;
  bool closed_ = false;
  std::string error_;            ///< set once by whoever fails first, before failed_
  std::atomic<bool> failed_{false};

  // Appender (owner thread) state.
  int fd_ = -1;                  ///< current segment (closed by the I/O thread)
  uint32_t seg_index_ = 0;
  uint64_t seg_bytes_ = 0;       ///< bytes of the current segment incl. not yet written
  uint64_t seg_records_ = 0;
  HostTime seg_first_host_;
  HostTime last_sync_request_;
  bool unsynced_ = false;        ///< batches submitted without a sync since the last sync
  uint64_t appended_ = 0;
  uint64_t segments_opened_ = 0;
  size_t cur_ = 0;               ///< index of the batch being filled

  // Shared with the I/O thread.
  std::vector<Batch> batches_;
  std::vector<size_t> free_;     ///< stack of free batch indices (capacity = buffer_count)
  std::vector<size_t> queue_;    ///< ring of submitted batch indices
  size_t q_head_ = 0, q_len_ = 0;
  uint64_t submitted_ = 0, completed_ = 0;
  bool stop_ = false;
  mutable std::mutex mu_;
  std::condition_variable cv_io_, cv_done_;
  std::thread io_;
  std::atomic<uint64_t> written_records_{0}, written_bytes_{0}, dropped_{0}, lost_{0}, syncs_{0};
  std::atomic<int64_t> max_sync_ns_{0};

  // I/O thread state.
  int io_fd_ = -1;
  uint64_t io_seg_written_ = 0;  ///< bytes of io_fd_'s segment written (whole records)
};

}  // namespace trolley::log
