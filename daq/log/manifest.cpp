#include "daq/log/manifest.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace trolley::log {

using nlohmann::json;

json Manifest::to_json() const {
  json j;
  j["format_version"] = format_version;
  j["run_name"] = run_name;
  j["start_unix_ns"] = start_unix.ns();
  j["start_host_ns"] = start_host.ns();
  j["stop_unix_ns"] = stop_unix.ns();
  j["stop_host_ns"] = stop_host.ns();
  j["software_version"] = software_version;
  j["host_name"] = host_name;
  json src = json::array();
  for (const auto& s : sources)
    src.push_back({{"id", s.id}, {"name", s.name}, {"kind", s.kind}, {"details", s.details}});
  j["sources"] = std::move(src);
  j["config_snapshot"] = config_snapshot;
  j["calibration_snapshot"] = calibration_snapshot;
  j["interrupted"] = interrupted;
  j["stop_reason"] = stop_reason;
  json seg = json::array();
  for (const auto& s : segments) seg.push_back({{"file", s.file}, {"records", s.records}, {"bytes", s.bytes}});
  j["segments"] = std::move(seg);
  j["extras"] = extras;
  return j;
}

namespace {
template <class T>
bool get(const json& j, const char* key, T& out, std::string& error, bool required = true) {
  const auto it = j.find(key);
  if (it == j.end()) {
    if (required) error = std::string(key) + ": missing";
    return !required;
  }
  try {
    out = it->get<T>();
  } catch (const json::exception& e) {
    error = std::string(key) + ": " + e.what();
    return false;
  }
  return true;
}
}  // namespace

bool Manifest::from_json(const json& j, Manifest& m, std::string& error) {
  if (!j.is_object()) {
    error = "manifest: not a JSON object";
    return false;
  }
  int64_t su = 0, sh = 0, eu = 0, eh = 0;
  if (!get(j, "format_version", m.format_version, error) || !get(j, "run_name", m.run_name, error) ||
      !get(j, "start_unix_ns", su, error) || !get(j, "start_host_ns", sh, error) ||
      !get(j, "stop_unix_ns", eu, error, false) || !get(j, "stop_host_ns", eh, error, false) ||
      !get(j, "software_version", m.software_version, error, false) ||
      !get(j, "host_name", m.host_name, error, false) ||
      !get(j, "config_snapshot", m.config_snapshot, error, false) ||
      !get(j, "calibration_snapshot", m.calibration_snapshot, error, false) ||
      !get(j, "interrupted", m.interrupted, error, false) ||
      !get(j, "stop_reason", m.stop_reason, error, false))
    return false;
  m.start_unix = UnixTime::from_ns(su);
  m.start_host = HostTime::from_ns(sh);
  m.stop_unix = UnixTime::from_ns(eu);
  m.stop_host = HostTime::from_ns(eh);
  m.sources.clear();
  m.segments.clear();
  if (auto it = j.find("sources"); it != j.end()) {
    if (!it->is_array()) {
      error = "sources: not an array";
      return false;
    }
    for (const auto& s : *it) {
      SourceInfo si;
      if (!s.is_object() || !get(s, "id", si.id, error) || !get(s, "name", si.name, error) ||
          !get(s, "kind", si.kind, error, false)) {
        error = "sources[]: " + (error.empty() ? std::string("not an object") : error);
        return false;
      }
      if (auto d = s.find("details"); d != s.end()) si.details = *d;
      m.sources.push_back(std::move(si));
    }
  }
  if (auto it = j.find("segments"); it != j.end() && it->is_array()) {
    for (const auto& s : *it) {
      SegmentInfo si;
      if (!s.is_object() || !get(s, "file", si.file, error) || !get(s, "records", si.records, error) ||
          !get(s, "bytes", si.bytes, error)) {
        error = "segments[]: " + (error.empty() ? std::string("not an object") : error);
        return false;
      }
      m.segments.push_back(std::move(si));
    }
  }
  if (auto it = j.find("extras"); it != j.end()) m.extras = *it;
  return true;
}

std::string Manifest::source_name(uint16_t id) const {
  for (const auto& s : sources)
    if (s.id == id) return s.name;
  return {};
}

bool fsync_dir(const std::filesystem::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return false;
  const int rc = ::fsync(fd);
  const int e = errno;
  ::close(fd);
  errno = e;
  return rc == 0;
}

bool write_manifest(const std::filesystem::path& dir, const Manifest& m, std::string& error) {
  const auto final_path = dir / "manifest.json";
  const auto tmp_path = dir / "manifest.json.tmp";
  const std::string text = m.to_json().dump(2) + "\n";
  auto fail = [&](const std::filesystem::path& p, const char* what) {
    error = p.string() + ": " + what + ": " + std::strerror(errno);
    return false;
  };
  const int fd = ::open(tmp_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return fail(tmp_path, "open");
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = ENOSPC;
      const int e = errno;
      ::close(fd);
      ::unlink(tmp_path.c_str());
      errno = e;
      return fail(tmp_path, "write");
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    ::unlink(tmp_path.c_str());
    errno = e;
    return fail(tmp_path, "fsync");
  }
  ::close(fd);
  if (::rename(tmp_path.c_str(), final_path.c_str()) != 0) return fail(final_path, "rename");
  if (!fsync_dir(dir)) return fail(dir, "fsync");
  return true;
}

bool read_manifest(const std::filesystem::path& dir, Manifest& m, std::string& error) {
  const auto path = dir / "manifest.json";
  std::ifstream in(path);
  if (!in) {
    error = path.string() + ": cannot open";
    return false;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  json j = json::parse(ss.str(), nullptr, false);
  if (j.is_discarded()) {
    error = path.string() + ": not valid JSON";
    return false;
  }
  std::string e;
  if (!Manifest::from_json(j, m, e)) {
    error = path.string() + ": " + e;
    return false;
  }
  return true;
}

std::string local_host_name() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return {};
  return buf;
}

}  // namespace trolley::log
