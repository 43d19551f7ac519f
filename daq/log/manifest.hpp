#pragma once
// manifest.json of a run directory: what was recorded, when, by which software on which host,
// from which sources, with which configuration. Field names are part of the log format
// (docs/log-format.md). Written atomically (temp file + fsync + rename + fsync of the directory)
// when the run starts and again when it closes; a run whose manifest still says
// "interrupted": true did not close cleanly (power cut, crash, writer error).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "timing/time.hpp"

namespace trolley::log {

/// One producer of records: the id in every record header's `source` field.
struct SourceInfo {
  uint16_t id = 0;
  std::string name;      ///< configured instance name, e.g. "gnss", "adc0"
  std::string kind;      ///< driver kind, e.g. "nmea", "modbus-adc", "pps", "daemon"
  nlohmann::json details = nlohmann::json::object();  ///< driver-specific (device path, rates ...)
};

/// Summary of one segment file, filled in by RunWriter::close().
struct SegmentInfo {
  std::string file;           ///< "segment-000000.trl"
  uint64_t records = 0;
  uint64_t bytes = 0;         ///< file size including the segment header
};

struct Manifest {
  uint16_t format_version = 0;    ///< set by the writer to kFormatVersion
  std::string run_name;
  UnixTime start_unix;            ///< CLOCK_REALTIME at start
  HostTime start_host;            ///< CLOCK_MONOTONIC at start
  UnixTime stop_unix;             ///< 0 until closed
  HostTime stop_host;             ///< 0 until closed
  std::string software_version;   ///< trolley::kVersion of the writer
  std::string host_name;
  std::vector<SourceInfo> sources;
  std::string config_snapshot;        ///< the daemon/simulator configuration, verbatim
  std::string calibration_snapshot;   ///< calibration file, verbatim
  bool interrupted = true;        ///< false only after a clean close
  std::string stop_reason;        ///< "" / "closed" / the writer error that stopped recording
  std::vector<SegmentInfo> segments;  ///< filled at close (empty while running / after a crash)
  nlohmann::json extras = nlohmann::json::object();  ///< free-form (simulator seed, operator ...)

  nlohmann::json to_json() const;
  /// Parses; on a missing or mistyped required field returns false with `error` = "key: reason".
  static bool from_json(const nlohmann::json& j, Manifest& out, std::string& error);
  /// Name of the source with `id`, or "" when unknown.
  std::string source_name(uint16_t id) const;
};

/// Writes `dir/manifest.json` atomically. False with `error` ("path: reason") on failure; the
/// previous manifest (if any) is then untouched.
bool write_manifest(const std::filesystem::path& dir, const Manifest& m, std::string& error);
/// Reads and parses `dir/manifest.json`. False with `error` on a missing file or bad content.
bool read_manifest(const std::filesystem::path& dir, Manifest& m, std::string& error);

/// gethostname(), "" if unavailable.
std::string local_host_name();

/// fsync of a directory (after creating or renaming entries in it). False on error (errno set).
bool fsync_dir(const std::filesystem::path& dir);

}  // namespace trolley::log
