#pragma once
// Run directories below the data directory: names, listing, and recovery of runs left open by a
// crash or power cut. A run directory is never reused: `start` refuses an existing name, and a
// recovered run keeps its records and is only marked.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "timing/time.hpp"

namespace trolley::daq {

/// "run-YYYYmmddTHHMMSSZ" (UTC) for a start without --name.
std::string default_run_name(UnixTime t);

struct RunSummary {
  std::string name;
  double start_unix_s = 0;     ///< seconds since 1970 (UTC)
  double duration_s = 0;       ///< stop - start; for an open/interrupted run: up to its last record if known
  uint64_t bytes = 0;          ///< sum of file sizes in the directory
  bool interrupted = false;
  std::string stop_reason;
  bool manifest_ok = true;
};

/// Every run directory in `data_dir`, sorted by name. Directories without a readable manifest are
/// listed with manifest_ok = false.
std::vector<RunSummary> list_runs(const std::filesystem::path& data_dir);

/// Result of recovering one run.
struct Recovery {
  std::string name;
  uint64_t records = 0;        ///< good records found
  uint64_t corrupt_bytes = 0;
  uint64_t truncated_tail_bytes = 0;
  bool ok = false;             ///< manifest rewritten
  std::string error;
};

/// Finds runs whose manifest says interrupted and that were never closed nor recovered
/// (stop_host == 0, no "recovery" extra), reads them (every CRC checked), and rewrites their
/// manifest: still interrupted = true, stop_reason "interrupted (recovered at start-up)", stop
/// time = the last record's host time mapped through the start times, segments listed, and
/// extras.recovery = {records, corrupt_bytes, truncated_tail_bytes, recovered_at_unix_ns}.
std::vector<Recovery> recover_interrupted_runs(const std::filesystem::path& data_dir);

}  // namespace trolley::daq
