#pragma once
// Recorder: the writer thread of the daemon. Drains a fixed set of RingSinks in batches into one
// RunWriter, round robin, so records of each source stay in that source's order (records of
// different sources interleave by drain pass, not by time; readers sort by time if they need to).
// Between passes with nothing to do it sleeps `idle_sleep` and calls RunWriter::poll() so the
// fdatasync interval holds when input stops. stop() drains everything still in the rings, then
// flushes; the caller then closes the writer (RunWriter::close) after updating the manifest.
//
// If the writer fails (disk full), the Recorder keeps draining the rings so producers never see
// a full ring because of it, and counts what it had to discard (discarded_records) — the log
// cannot hold it any more, status must show it.
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "daq/log/ring_sink.hpp"
#include "daq/log/writer.hpp"

namespace trolley::log {

struct RecorderOptions {
  size_t batch_records = 256;                    ///< per ring per pass
  Duration idle_sleep = Duration::from_ms(2);    ///< when a pass found nothing
};

struct RecorderCounters {
  uint64_t records = 0;            ///< handed to the writer successfully
  uint64_t bytes = 0;              ///< their payload bytes
  uint64_t discarded_records = 0;  ///< drained after a writer failure (or refused by it)
  uint64_t passes = 0;
};

class Recorder {
 public:
  /// The sinks and the writer must outlive the Recorder.
  Recorder(RunWriter& writer, std::vector<RingSink*> sinks, RecorderOptions options = {});
  ~Recorder();  ///< stop()
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Starts the thread.
  void start();
  /// Stops the thread after draining every ring and flushing the writer. Producers should have
  /// stopped first, otherwise their last records may stay in the rings. Idempotent.
  void stop();
  /// One pass over every ring (what the thread does); for single-threaded use and tests.
  /// Returns the records moved.
  size_t drain_once();

  RecorderCounters counters() const;
  bool running() const { return thread_.joinable(); }

 private:
  void run(std::stop_token st);

  RunWriter& writer_;
  std::vector<RingSink*> sinks_;
  RecorderOptions opt_;
  std::jthread thread_;
  std::atomic<uint64_t> records_{0}, bytes_{0}, discarded_{0}, passes_{0};
};

}  // namespace trolley::log
