#pragma once
// Operating-system settings of trolleyd: real-time scheduling, CPU affinity, memory locking,
// free disk space, and the systemd notification protocol (sd_notify(3)).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "timing/time.hpp"

namespace trolley::daq {

/// Puts the calling thread under SCHED_FIFO at `priority` (1..99; 0 leaves it SCHED_OTHER) and
/// pins it to `cpu` (-1 = any). Returns an empty string on success, else a warning such as
/// "SCHED_FIFO 50: Operation not permitted (needs CAP_SYS_NICE or LimitRTPRIO)"; the thread runs
/// on with normal scheduling in that case.
std::string apply_thread_rt(int priority, int cpu);

/// mlockall(MCL_CURRENT | MCL_FUTURE). Empty on success, else the warning text.
std::string lock_memory();

/// Free space for an unprivileged writer (statvfs f_bavail) and total size of the file system
/// holding `path`.
struct DiskSpace {
  uint64_t free_bytes = 0;
  uint64_t total_bytes = 0;
};
std::optional<DiskSpace> disk_space(const std::filesystem::path& path);

/// sd_notify wrapper. All calls are no-ops when not started by systemd (NOTIFY_SOCKET unset).
class Notifier {
 public:
  Notifier();
  void ready(const std::string& status);
  void status(const std::string& status);
  void stopping();
  /// Sends WATCHDOG=1 if at least half the watchdog interval passed since the last one.
  void watchdog(HostTime now = host_now());
  /// The watchdog interval systemd asked for (WatchdogSec); zero when disabled.
  Duration watchdog_interval() const { return watchdog_; }

 private:
  Duration watchdog_;
  HostTime last_kick_;
};

}  // namespace trolley::daq
