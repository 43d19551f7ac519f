#include "daq/core/runs.hpp"

#include <algorithm>
#include <ctime>

#include "daq/log/manifest.hpp"
#include "daq/log/reader.hpp"

namespace trolley::daq {

std::string default_run_name(UnixTime t) {
  const std::time_t secs = static_cast<std::time_t>(t.ns() / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "run-%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

namespace {
uint64_t dir_bytes(const std::filesystem::path& dir) {
  uint64_t total = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    std::error_code ec2;
    if (e.is_regular_file(ec2)) total += e.file_size(ec2);
  }
  return total;
}
}  // namespace

std::vector<RunSummary> list_runs(const std::filesystem::path& data_dir) {
  std::vector<RunSummary> runs;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(data_dir, ec)) {
    std::error_code ec2;
    if (!e.is_directory(ec2)) continue;
    const std::string name = e.path().filename().string();
    if (name.empty() || name.front() == '.') continue;
    RunSummary r;
    r.name = name;
    r.bytes = dir_bytes(e.path());
    log::Manifest m;
    std::string error;
    if (!log::read_manifest(e.path(), m, error)) {
      r.manifest_ok = false;
      r.stop_reason = error;
    } else {
      r.start_unix_s = m.start_unix.seconds();
      if (m.stop_host.ns() != 0) r.duration_s = (m.stop_host - m.start_host).seconds();
      r.interrupted = m.interrupted;
      r.stop_reason = m.stop_reason;
    }
    runs.push_back(std::move(r));
  }
  std::sort(runs.begin(), runs.end(), [](const RunSummary& a, const RunSummary& b) { return a.name < b.name; });
  return runs;
}

std::vector<Recovery> recover_interrupted_runs(const std::filesystem::path& data_dir) {
  std::vector<Recovery> out;
  std::error_code ec;
  std::vector<std::filesystem::path> dirs;
  for (const auto& e : std::filesystem::directory_iterator(data_dir, ec)) {
    std::error_code ec2;
    if (e.is_directory(ec2)) dirs.push_back(e.path());
  }
  std::sort(dirs.begin(), dirs.end());
  for (const auto& dir : dirs) {
    log::Manifest m;
    std::string error;
    if (!log::read_manifest(dir, m, error)) continue;  // not a run (or unreadable): left alone
    if (!m.interrupted || m.stop_host.ns() != 0 || m.extras.contains("recovery")) continue;
    Recovery r;
    r.name = dir.filename().string();
    log::RunReader reader;
    if (!reader.open(dir, error)) {
      r.error = error;
      out.push_back(r);
      continue;
    }
    log::RecordView v;
    HostTime last = m.start_host;
    while (reader.next(v)) {
      ++r.records;
      if (v.header.host_time > last) last = v.header.host_time;
    }
    const log::ReadStats st = reader.stats();
    r.corrupt_bytes = st.corrupt_bytes;
    r.truncated_tail_bytes = st.truncated_tail_bytes;
    m.interrupted = true;
    m.stop_reason = "interrupted (recovered at start-up)";
    m.stop_host = last;
    m.stop_unix = m.start_unix + (last - m.start_host);
    m.segments.clear();
    for (const auto& f : reader.segment_files()) {
      log::SegmentInfo si;
      si.file = f.filename().string();
      std::error_code ec3;
      si.bytes = std::filesystem::file_size(f, ec3);
      m.segments.push_back(si);
    }
    m.extras["recovery"] = {{"records", r.records},
                            {"corrupt_bytes", r.corrupt_bytes},
                            {"truncated_tail_bytes", r.truncated_tail_bytes},
                            {"recovered_at_unix_ns", unix_now().ns()}};
    r.ok = log::write_manifest(dir, m, r.error);
    out.push_back(r);
  }
  return out;
}

}  // namespace trolley::daq
