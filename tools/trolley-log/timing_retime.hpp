#pragma once
// Offline re-timing of a run for trolley-log subcommands (`timing`, `export --retime`).
// Defined in cmd_timing.cpp; see docs/timing.md.
#include <string>

#include "timing/offline.hpp"

namespace trolley::logtool {

/// Reads run directory `run` (PPS events, time messages — or raw NMEA when the log has none)
/// and builds its two-sided offline timeline. False with `error` when the run is unreadable.
bool load_run_timeline(const std::string& run, timing::OfflineTimeline& out, std::string& error);

}  // namespace trolley::logtool
