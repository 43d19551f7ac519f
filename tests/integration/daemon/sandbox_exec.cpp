// sandbox_exec: runs a program under the sandbox settings of a systemd unit file, as far as a
// process can apply them without systemd (the test machine has no running systemd), so that a
// test shows the daemon still works inside the unit's limits. Test helper, not installed.
//
//   sandbox_exec --unit FILE [--rw PATH]... -- PROGRAM [ARGS...]
//
// --rw names the paths the unit makes writable (StateDirectory=, RuntimeDirectory=: the test's
// data and socket directories stand in for /var/lib/trolleyd and /run/trolleyd). Settings are
// read from the [Service] section of FILE itself, so the test cannot drift from the unit.
// Applied, in this order (one "sandbox: applied ..." or "sandbox: not applied ... (why)" line
// on stderr for each setting the unit has):
//   UMask=, Limit{MEMLOCK,RTPRIO,RTTIME,NOFILE}=        umask(2), setrlimit(2)
//   PrivateMounts=, ProtectSystem=strict, ProtectKernelTunables=, ProtectProc=, ProcSubset=
//                                                      a private mount namespace: everything
//                                                      read-only but the --rw paths, a new
//                                                      /proc with hidepid= and subset=pid
//   CapabilityBoundingSet=                             PR_CAPBSET_DROP of every other capability
//   NoNewPrivileges=                                   PR_SET_NO_NEW_PRIVS
//   SystemCallFilter=, SystemCallErrorNumber=, SystemCallArchitectures=native
//                                                      a seccomp allow list, groups expanded by
//                                                      `systemd-analyze syscall-filter` (the
//                                                      definitions of the installed systemd)
//   RestrictAddressFamilies=, MemoryDenyWriteExecute=, RestrictNamespaces=, RestrictSUIDSGID=
//                                                      seccomp filters built like systemd's
// Everything else (User=, DevicePolicy=, IPAddressDeny=, PrivateTmp=, ProtectHome=, ...) needs
// systemd or a different machine and is reported as not applied. Exits 125 when a setting it
// knows cannot be applied where it should be (bad value, filter does not load).
#include <errno.h>
#include <fcntl.h>
#include <sched.h>
#include <seccomp.h>
#include <sys/mman.h>
#include <sys/mount.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/shm.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

[[noreturn]] void die(const std::string& what) {
  std::fprintf(stderr, "sandbox: %s\n", what.c_str());
  std::exit(125);
}
void applied(const std::string& what) { std::fprintf(stderr, "sandbox: applied %s\n", what.c_str()); }
void not_applied(const std::string& what, const std::string& why) {
  std::fprintf(stderr, "sandbox: not applied %s (%s)\n", what.c_str(), why.c_str());
}

std::vector<std::string> words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> w;
  for (std::string t; in >> t;) w.push_back(t);
  return w;
}

/// Every Key=Value of the [Service] section, in file order (a key may repeat).
std::vector<std::pair<std::string, std::string>> read_service(const std::string& path) {
  std::ifstream in(path);
  if (!in) die(path + ": cannot read");
  std::vector<std::pair<std::string, std::string>> kv;
  bool service = false;
  for (std::string line; std::getline(in, line);) {
    const auto b = line.find_first_not_of(" \t");
    if (b == std::string::npos || line[b] == '#' || line[b] == ';') continue;
    line = line.substr(b);
    if (line[0] == '[') {
      service = line.rfind("[Service]", 0) == 0;
      continue;
    }
    const auto eq = line.find('=');
    if (!service || eq == std::string::npos) continue;
    kv.emplace_back(line.substr(0, eq), line.substr(eq + 1));
  }
  return kv;
}

bool yes(const std::string& v) { return v == "yes" || v == "true" || v == "on" || v == "1"; }

/// systemd's system-call groups as the installed systemd defines them.
std::map<std::string, std::vector<std::string>> syscall_groups() {
  std::map<std::string, std::vector<std::string>> groups;
  FILE* p = ::popen("systemd-analyze syscall-filter 2>/dev/null", "r");
  if (!p) return groups;
  std::string current;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) {
    std::string line(buf);
    while (!line.empty() && (line.back() == '\n' || line.back() == ' ')) line.pop_back();
    if (line.empty()) {
      current.clear();
      continue;
    }
    if (line[0] == '@') {
      current = line;
      groups[current];
      continue;
    }
    const auto b = line.find_first_not_of(' ');
    if (current.empty() || b == std::string::npos || line[b] == '#') continue;
    groups[current].push_back(line.substr(b));
  }
  ::pclose(p);
  return groups;
}

void expand(const std::string& name, const std::map<std::string, std::vector<std::string>>& groups,
            std::set<std::string>& out) {
  if (name.empty() || name[0] != '@') {
    out.insert(name);
    return;
  }
  const auto g = groups.find(name);
  if (g == groups.end()) die("SystemCallFilter: unknown group " + name + " (systemd-analyze syscall-filter)");
  for (const auto& e : g->second) expand(e, groups, out);
}

rlim_t parse_limit(const std::string& key, const std::string& v) {
  if (v == "infinity") return RLIM_INFINITY;
  char* end = nullptr;
  const unsigned long long n = std::strtoull(v.c_str(), &end, 10);
  if (end == v.c_str()) die(key + ": cannot read " + v);
  const std::string suffix(end);
  unsigned long long mult = 1;
  if (suffix == "K") mult = 1ULL << 10;
  else if (suffix == "M") mult = 1ULL << 20;
  else if (suffix == "G") mult = 1ULL << 30;
  else if (!suffix.empty()) die(key + ": cannot read " + v);
  return static_cast<rlim_t>(n * mult);
}

int capability_number(const std::string& name) {
  static const char* const kNames[] = {
      "CAP_CHOWN", "CAP_DAC_OVERRIDE", "CAP_DAC_READ_SEARCH", "CAP_FOWNER", "CAP_FSETID", "CAP_KILL",
      "CAP_SETGID", "CAP_SETUID", "CAP_SETPCAP", "CAP_LINUX_IMMUTABLE", "CAP_NET_BIND_SERVICE",
      "CAP_NET_BROADCAST", "CAP_NET_ADMIN", "CAP_NET_RAW", "CAP_IPC_LOCK", "CAP_IPC_OWNER", "CAP_SYS_MODULE",
      "CAP_SYS_RAWIO", "CAP_SYS_CHROOT", "CAP_SYS_PTRACE", "CAP_SYS_PACCT", "CAP_SYS_ADMIN", "CAP_SYS_BOOT",
      "CAP_SYS_NICE", "CAP_SYS_RESOURCE", "CAP_SYS_TIME", "CAP_SYS_TTY_CONFIG", "CAP_MKNOD", "CAP_LEASE",
      "CAP_AUDIT_WRITE", "CAP_AUDIT_CONTROL", "CAP_SETFCAP", "CAP_MAC_OVERRIDE", "CAP_MAC_ADMIN", "CAP_SYSLOG",
      "CAP_WAKE_ALARM", "CAP_BLOCK_SUSPEND", "CAP_AUDIT_READ", "CAP_PERFMON", "CAP_BPF", "CAP_CHECKPOINT_RESTORE"};
  for (size_t i = 0; i < sizeof kNames / sizeof kNames[0]; ++i)
    if (name == kNames[i]) return static_cast<int>(i);
  die("CapabilityBoundingSet: unknown capability " + name);
}

int address_family(const std::string& name) {
  static const std::map<std::string, int> kFamilies = {
      {"AF_UNIX", AF_UNIX}, {"AF_LOCAL", AF_UNIX}, {"AF_INET", AF_INET}, {"AF_INET6", AF_INET6},
      {"AF_NETLINK", AF_NETLINK}, {"AF_PACKET", AF_PACKET}, {"AF_CAN", AF_CAN}, {"AF_BLUETOOTH", AF_BLUETOOTH}};
  const auto f = kFamilies.find(name);
  if (f == kFamilies.end()) die("RestrictAddressFamilies: family " + name + " not known to this helper");
  return f->second;
}

void load(scmp_filter_ctx ctx, const std::string& what) {
  const int rc = seccomp_load(ctx);
  seccomp_release(ctx);
  if (rc != 0) die(what + ": seccomp_load: " + std::strerror(-rc));
  applied(what);
}

void add(scmp_filter_ctx ctx, uint32_t action, int nr, std::vector<scmp_arg_cmp> cmp, const char* what) {
  const int rc = seccomp_rule_add_array(ctx, action, nr, static_cast<unsigned>(cmp.size()), cmp.data());
  if (rc != 0) die(std::string(what) + ": seccomp_rule_add: " + std::strerror(-rc));
}

}  // namespace

int main(int argc, char** argv) {
  std::string unit;
  std::vector<std::string> rw;
  int i = 1;
  for (; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--unit" && i + 1 < argc) unit = argv[++i];
    else if (a == "--rw" && i + 1 < argc) rw.emplace_back(argv[++i]);
    else if (a == "--") { ++i; break; }
    else die("usage: sandbox_exec --unit FILE [--rw PATH]... -- PROGRAM [ARGS...]");
  }
  if (unit.empty() || i >= argc) die("usage: sandbox_exec --unit FILE [--rw PATH]... -- PROGRAM [ARGS...]");
  const auto kv = read_service(unit);
  const auto groups = syscall_groups();  // before any filter: runs systemd-analyze
  auto last = [&](const std::string& key) {
    std::string v;
    bool found = false;
    for (const auto& [k, val] : kv)
      if (k == key) v = val, found = true;
    return found ? std::optional<std::string>(v) : std::nullopt;
  };

  // ---- process attributes -----------------------------------------------------------------------
  if (auto v = last("UMask")) {
    ::umask(static_cast<mode_t>(std::strtoul(v->c_str(), nullptr, 8)));
    applied("UMask=" + *v);
  }
  for (const auto& [key, res] : std::vector<std::pair<std::string, int>>{
           {"LimitMEMLOCK", RLIMIT_MEMLOCK}, {"LimitRTPRIO", RLIMIT_RTPRIO}, {"LimitRTTIME", RLIMIT_RTTIME},
           {"LimitNOFILE", RLIMIT_NOFILE}}) {
    const auto v = last(key);
    if (!v) continue;
    const rlimit rl{parse_limit(key, *v), parse_limit(key, *v)};
    if (::setrlimit(res, &rl) != 0) not_applied(key + "=" + *v, std::string("setrlimit: ") + std::strerror(errno));
    else applied(key + "=" + *v);
  }

  // ---- mount namespace: read-only system, writable state, a restricted /proc -------------------
  const bool strict = last("ProtectSystem").value_or("no") == "strict";
  const bool tunables = yes(last("ProtectKernelTunables").value_or("no"));
  const std::string protect_proc = last("ProtectProc").value_or("default");
  const std::string proc_subset = last("ProcSubset").value_or("all");
  const bool private_mounts = yes(last("PrivateMounts").value_or("no"));
  if (strict || tunables || protect_proc != "default" || proc_subset != "all" || private_mounts) {
    if (::unshare(CLONE_NEWNS) != 0 || ::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
      not_applied("PrivateMounts=, ProtectSystem=, ProtectKernelTunables=, ProtectProc=, ProcSubset=",
                  std::string("no private mount namespace: ") + std::strerror(errno));
    } else {
      if (private_mounts) applied("PrivateMounts=yes");
      if (strict || tunables) {
        for (const auto& p : rw)
          if (::mount(p.c_str(), p.c_str(), nullptr, MS_BIND | MS_REC, nullptr) != 0)
            die("bind " + p + ": " + std::strerror(errno));
        mount_attr ro{};
        ro.attr_set = MOUNT_ATTR_RDONLY;
        // strict: the whole tree; ProtectKernelTunables alone: /proc/sys and /sys.
        const std::vector<std::string> ro_paths = strict ? std::vector<std::string>{"/"}
                                                         : std::vector<std::string>{"/proc/sys", "/sys"};
        bool ok = true;
        for (const auto& p : ro_paths)
          if (::mount_setattr(AT_FDCWD, p.c_str(), AT_RECURSIVE, &ro, sizeof ro) != 0) ok = false;
        mount_attr rwa{};
        rwa.attr_clr = MOUNT_ATTR_RDONLY;
        for (const auto& p : rw)
          if (ok && ::mount_setattr(AT_FDCWD, p.c_str(), AT_RECURSIVE, &rwa, sizeof rwa) != 0) ok = false;
        if (!ok) not_applied("ProtectSystem=strict", std::string("mount_setattr: ") + std::strerror(errno));
        else applied(std::string(strict ? "ProtectSystem=strict (ReadWritePaths: the --rw paths)" : "") +
                     (strict && tunables ? ", " : "") + (tunables ? "ProtectKernelTunables=yes" : ""));
      }
      if (protect_proc != "default" || proc_subset != "all") {
        std::string opts;
        if (protect_proc != "default") opts = "hidepid=" + protect_proc;
        if (proc_subset == "pid") opts += std::string(opts.empty() ? "" : ",") + "subset=pid";
        if (::mount("proc", "/proc", "proc", MS_NOSUID | MS_NODEV | MS_NOEXEC, opts.c_str()) != 0)
          not_applied("ProtectProc=" + protect_proc + ", ProcSubset=" + proc_subset,
                      std::string("mount proc: ") + std::strerror(errno));
        else applied("ProtectProc=" + protect_proc + ", ProcSubset=" + proc_subset + " (proc " + opts + ")");
      }
    }
  }

  // ---- capabilities, no new privileges ------------------------------------------------------------
  if (auto v = last("CapabilityBoundingSet")) {
    std::set<int> keep;
    for (const auto& c : words(*v)) keep.insert(capability_number(c));
    int last_cap = 40;
    if (std::ifstream f("/proc/sys/kernel/cap_last_cap"); f) f >> last_cap;
    bool ok = true;
    for (int c = 0; c <= last_cap; ++c)
      if (!keep.count(c) && ::prctl(PR_CAPBSET_DROP, c, 0, 0, 0) != 0) ok = false;
    if (ok) applied("CapabilityBoundingSet=" + *v);
    else not_applied("CapabilityBoundingSet=" + *v, std::string("PR_CAPBSET_DROP: ") + std::strerror(errno));
  }
  // seccomp needs no_new_privs without CAP_SYS_ADMIN anyway.
  if (::prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) die(std::string("PR_SET_NO_NEW_PRIVS: ") + std::strerror(errno));
  if (yes(last("NoNewPrivileges").value_or("no"))) applied("NoNewPrivileges=yes");
  if (::prctl(PR_GET_SECCOMP, 0, 0, 0, 0) < 0 && errno == EINVAL) {
    not_applied("SystemCallFilter= and the other seccomp settings", "kernel without seccomp");
  } else {
    // ---- RestrictAddressFamilies -----------------------------------------------------------------
    if (auto v = last("RestrictAddressFamilies"); v && !v->empty() && (*v)[0] != '~') {
      std::set<int> ok;
      for (const auto& f : words(*v)) ok.insert(address_family(f));
      scmp_filter_ctx ctx = seccomp_init(SCMP_ACT_ALLOW);
      for (int af = 0; af < AF_MAX; ++af)
        if (!ok.count(af))
          add(ctx, SCMP_ACT_ERRNO(EAFNOSUPPORT), SCMP_SYS(socket), {SCMP_A0(SCMP_CMP_EQ, static_cast<scmp_datum_t>(af))},
              "RestrictAddressFamilies");
      add(ctx, SCMP_ACT_ERRNO(EAFNOSUPPORT), SCMP_SYS(socket), {SCMP_A0(SCMP_CMP_GE, AF_MAX)}, "RestrictAddressFamilies");
      load(ctx, "RestrictAddressFamilies=" + *v);
    }
    // ---- MemoryDenyWriteExecute ------------------------------------------------------------------
    if (yes(last("MemoryDenyWriteExecute").value_or("no"))) {
      scmp_filter_ctx ctx = seccomp_init(SCMP_ACT_ALLOW);
      const scmp_datum_t wx = PROT_WRITE | PROT_EXEC;
      add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(mmap), {SCMP_A2(SCMP_CMP_MASKED_EQ, wx, wx)}, "MemoryDenyWriteExecute");
      add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(mprotect), {SCMP_A2(SCMP_CMP_MASKED_EQ, PROT_EXEC, PROT_EXEC)},
          "MemoryDenyWriteExecute");
      add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(pkey_mprotect), {SCMP_A2(SCMP_CMP_MASKED_EQ, PROT_EXEC, PROT_EXEC)},
          "MemoryDenyWriteExecute");
      add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(shmat), {SCMP_A2(SCMP_CMP_MASKED_EQ, SHM_EXEC, SHM_EXEC)},
          "MemoryDenyWriteExecute");
      load(ctx, "MemoryDenyWriteExecute=yes");
    }
    // ---- RestrictNamespaces=yes ------------------------------------------------------------------
    if (yes(last("RestrictNamespaces").value_or("no"))) {
      scmp_filter_ctx ctx = seccomp_init(SCMP_ACT_ALLOW);
      for (const scmp_datum_t f : {CLONE_NEWNS, CLONE_NEWUTS, CLONE_NEWIPC, CLONE_NEWUSER, CLONE_NEWPID, CLONE_NEWNET,
                                   CLONE_NEWCGROUP}) {
        add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(unshare), {SCMP_A0(SCMP_CMP_MASKED_EQ, f, f)}, "RestrictNamespaces");
        add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(clone), {SCMP_A0(SCMP_CMP_MASKED_EQ, f, f)}, "RestrictNamespaces");
      }
      add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(setns), {}, "RestrictNamespaces");
      // clone3 passes its flags in memory a filter cannot read: ENOSYS makes glibc use clone.
      add(ctx, SCMP_ACT_ERRNO(ENOSYS), SCMP_SYS(clone3), {}, "RestrictNamespaces");
      load(ctx, "RestrictNamespaces=yes");
    }
    // ---- RestrictSUIDSGID=yes (mode changes; systemd also covers file creation) --------------------
    if (yes(last("RestrictSUIDSGID").value_or("no"))) {
      scmp_filter_ctx ctx = seccomp_init(SCMP_ACT_ALLOW);
      for (const scmp_datum_t bit : {S_ISUID, S_ISGID}) {
        add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(chmod), {SCMP_A1(SCMP_CMP_MASKED_EQ, bit, bit)}, "RestrictSUIDSGID");
        add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(fchmod), {SCMP_A1(SCMP_CMP_MASKED_EQ, bit, bit)}, "RestrictSUIDSGID");
        add(ctx, SCMP_ACT_ERRNO(EPERM), SCMP_SYS(fchmodat), {SCMP_A2(SCMP_CMP_MASKED_EQ, bit, bit)}, "RestrictSUIDSGID");
      }
      load(ctx, "RestrictSUIDSGID=yes (chmod family)");
    }
    // Last: once it is loaded, seccomp(2) itself is no longer allowed.
    // ---- SystemCallFilter ------------------------------------------------------------------------
    std::set<std::string> allow;
    bool allow_list = false, any = false;
    for (const auto& [k, v] : kv) {
      if (k != "SystemCallFilter") continue;
      if (v.empty()) {
        allow.clear();
        any = false;
        continue;
      }
      const bool invert = v[0] == '~';
      if (!any) allow_list = !invert;
      any = true;
      if (!allow_list) die("SystemCallFilter: deny lists are not implemented by this helper");
      std::set<std::string> names;
      for (const auto& w : words(invert ? v.substr(1) : v)) expand(w, groups, names);
      for (const auto& n : names) {
        if (invert) allow.erase(n);
        else allow.insert(n);
      }
    }
    if (any) {
      if (groups.empty()) die("SystemCallFilter: systemd-analyze syscall-filter gave no groups");
      // systemd always permits these, listed or not (systemd.exec(5)).
      for (const char* n : {"execve", "exit", "exit_group", "getrlimit", "rt_sigreturn", "sigreturn"}) allow.insert(n);
      const std::string errno_name = last("SystemCallErrorNumber").value_or("");
      uint32_t deny = SCMP_ACT_KILL_PROCESS;
      if (errno_name == "EPERM") deny = SCMP_ACT_ERRNO(EPERM);
      else if (!errno_name.empty()) die("SystemCallErrorNumber=" + errno_name + ": only EPERM is implemented here");
      const std::string arch = last("SystemCallArchitectures").value_or("");
      if (!arch.empty() && arch != "native") die("SystemCallArchitectures=" + arch + ": only native is implemented");
      // seccomp_init covers the native ABI only; any other ABI gets the bad-architecture action.
      scmp_filter_ctx ctx = seccomp_init(deny);
      if (!ctx) die("seccomp_init failed");
      seccomp_attr_set(ctx, SCMP_FLTATR_ACT_BADARCH, SCMP_ACT_KILL_PROCESS);
      size_t n_allowed = 0;
      for (const auto& n : allow) {
        const int nr = seccomp_syscall_resolve_name(n.c_str());
        if (nr < 0) continue;  // not a system call of this architecture
        if (seccomp_rule_add(ctx, SCMP_ACT_ALLOW, nr, 0) == 0) ++n_allowed;
      }
      load(ctx, "SystemCallFilter= (" + std::to_string(n_allowed) + " system calls allowed, others " +
                    (errno_name.empty() ? std::string("kill") : errno_name) + ")" +
                    (arch.empty() ? "" : ", SystemCallArchitectures=native"));
    }
  }

  // ---- what a process cannot apply for itself ------------------------------------------------------
  for (const char* key : {"User", "Group", "SupplementaryGroups", "DevicePolicy", "DeviceAllow", "IPAddressDeny",
                          "IPAddressAllow", "PrivateTmp", "ProtectHome", "ProtectKernelModules", "ProtectKernelLogs",
                          "ProtectControlGroups", "ProtectClock", "ProtectHostname", "LockPersonality", "RemoveIPC"}) {
    if (auto v = last(key))
      not_applied(std::string(key) + "=" + *v,
                  "not emulated: needs the service manager (user, cgroup device and IP filters, kernel log and "
                  "clock devices) or would hide the test's own files in /tmp");
  }
  ::execv(argv[i], argv + i);
  die(std::string("exec ") + argv[i] + ": " + std::strerror(errno));
}
