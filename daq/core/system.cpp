#include "daq/core/system.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/statvfs.h>
#include <systemd/sd-daemon.h>

#include <cerrno>
#include <cstring>

namespace trolley::daq {

std::string apply_thread_rt(int priority, int cpu) {
  std::string warn;
  if (priority > 0) {
    sched_param sp{};
    sp.sched_priority = priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc != 0) {
      warn = "SCHED_FIFO " + std::to_string(priority) + ": " + std::strerror(rc) +
             " (needs CAP_SYS_NICE or LimitRTPRIO); running with normal scheduling";
    }
  }
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<size_t>(cpu), &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (rc != 0) {
      if (!warn.empty()) warn += "; ";
      warn += "affinity to CPU " + std::to_string(cpu) + ": " + std::strerror(rc);
    }
  }
  return warn;
}

std::string lock_memory() {
  if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) return {};
  return std::string("mlockall: ") + std::strerror(errno) +
         " (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity); memory may be paged";
}

std::optional<DiskSpace> disk_space(const std::filesystem::path& path) {
  struct statvfs s;
  if (::statvfs(path.c_str(), &s) != 0) return std::nullopt;
  return DiskSpace{static_cast<uint64_t>(s.f_bavail) * s.f_frsize, static_cast<uint64_t>(s.f_blocks) * s.f_frsize};
}

Notifier::Notifier() {
  uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_ = Duration::from_us(static_cast<int64_t>(usec));
}

void Notifier::ready(const std::string& status) {
  sd_notifyf(0, "READY=1\nSTATUS=%s", status.c_str());
}

void Notifier::status(const std::string& status) { sd_notifyf(0, "STATUS=%s", status.c_str()); }

void Notifier::stopping() { sd_notify(0, "STOPPING=1"); }

void Notifier::watchdog(HostTime now) {
  if (watchdog_ <= Duration()) return;
  if (last_kick_ == HostTime() || now - last_kick_ >= watchdog_ / 2) {
    sd_notify(0, "WATCHDOG=1");
    last_kick_ = now;
  }
}

}  // namespace trolley::daq
