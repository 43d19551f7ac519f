// trolley-log info RUN [--json]: what a run holds — manifest, sources, record counts per source
// and type, time spans, gaps, sequence continuity, damage, and the verify verdict.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "daq/log/record_json.hpp"
#include "drivers/kinds/kinds.hpp"
#include "daq/log/summary.hpp"
#include "timing/utc.hpp"
#include "tools/trolley-log/command.hpp"

namespace trolley::logtool {
namespace {

std::string iso_unix(int64_t ns) {
  if (ns == 0) return "-";
  const int64_t s = ns >= 0 ? ns / 1000000000 : (ns - 999999999) / 1000000000;
  int y, m, d;
  timing::civil_from_days(s >= 0 ? s / 86400 : (s - 86399) / 86400, y, m, d);
  const int64_t sod = s - (s >= 0 ? s / 86400 : (s - 86399) / 86400) * 86400;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", y, m, d, static_cast<int>(sod / 3600),
                static_cast<int>(sod / 60 % 60), static_cast<int>(sod % 60), static_cast<int>((ns - s * 1000000000) / 1000000));
  return buf;
}

std::string iso_gps(int64_t ns) {
  if (ns == kUnknownTimeNs) return "unknown";
  const auto u = timing::utc_from_gps(GpsTime::from_ns(ns));
  char buf[48];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%06.3fZ (UTC)", u.year, u.month, u.day, u.hour, u.minute,
                static_cast<double>(u.second_ns) * 1e-9);
  return buf;
}

const char* verdict_word(log::Verdict v) {
  return v == log::Verdict::Clean ? "clean" : v == log::Verdict::Damaged ? "damaged" : "unreadable";
}

std::string type_label(uint16_t code) {
  const auto n = log::type_name(static_cast<log::RecordType>(code));
  return n == "unknown" ? "type" + std::to_string(code) : std::string(n);
}

struct InfoOptions {
  std::string run;
  bool json = false;
};

int info(const InfoOptions& opt) {
  const std::string& run = opt.run;
  const bool json = opt.json;
  log::RunReader rd;
  std::string err;
  if (!rd.open(run, err)) {
    std::fprintf(stderr, "trolley-log info: %s\n", err.c_str());
    return 2;
  }
  const auto s = log::summarize(rd);
  const auto& m = rd.manifest();
  if (json) {
    nlohmann::ordered_json j;
    j["run"] = run;
    j["manifest_ok"] = rd.manifest_ok();
    if (rd.manifest_ok()) {
      auto mj = m.to_json();
      mj.erase("config_snapshot");
      mj.erase("calibration_snapshot");
      j["manifest"] = mj;
    } else {
      j["manifest_error"] = rd.manifest_error();
    }
    j["records"] = s.records;
    j["first_host_ns"] = s.first_host.ns();
    j["last_host_ns"] = s.last_host.ns();
    j["first_gps_ns"] = s.first_gps_ns == kUnknownTimeNs ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(s.first_gps_ns);
    j["last_gps_ns"] = s.last_gps_ns == kUnknownTimeNs ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(s.last_gps_ns);
    nlohmann::ordered_json srcs = nlohmann::ordered_json::array();
    for (const auto& [id, src] : s.sources) {
      nlohmann::ordered_json o;
      o["id"] = id;
      o["name"] = m.source_name(id);
      o["records"] = src.records;
      o["payload_bytes"] = src.payload_bytes;
      nlohmann::ordered_json types = nlohmann::ordered_json::object();
      for (const auto& [t, n] : src.records_by_type) types[type_label(t)] = n;
      o["types"] = types;
      o["first_host_ns"] = src.first_host.ns();
      o["last_host_ns"] = src.last_host.ns();
      o["gaps"] = src.gaps;
      o["gap_lost_records"] = src.gap_lost_records;
      o["gap_lost_bytes"] = src.gap_lost_bytes;
      o["unexplained_missing"] = src.unexplained_missing;
      o["sequence_backwards"] = src.sequence_backwards;
      o["device_errors"] = src.device_errors;
      srcs.push_back(o);
    }
    j["sources"] = srcs;
    j["corrupt_spans"] = s.stats.corrupt_spans;
    j["corrupt_bytes"] = s.stats.corrupt_bytes;
    j["truncated_tail_bytes"] = s.stats.truncated_tail_bytes;
    j["bad_segment_headers"] = s.stats.bad_segment_headers;
    j["missing_segments"] = s.stats.missing_segments;
    j["unknown_types"] = s.stats.unknown_types;
    j["segments"] = s.stats.segments;
    j["problems"] = s.problems;
    j["warnings"] = s.warnings;
    j["verdict"] = verdict_word(s.verdict);
    std::printf("%s\n", j.dump(2).c_str());
    return static_cast<int>(s.verdict);
  }
  std::printf("run         %s\n", run.c_str());
  if (rd.manifest_ok()) {
    std::printf("name        %s\n", m.run_name.c_str());
    std::printf("software    trolley %s, format %u, host %s\n", m.software_version.c_str(), m.format_version, m.host_name.c_str());
    std::printf("start       %s  (host %.3f s)\n", iso_unix(m.start_unix.ns()).c_str(), m.start_host.seconds());
    std::printf("stop        %s  (host %.3f s)\n", iso_unix(m.stop_unix.ns()).c_str(), m.stop_host.seconds());
    std::printf("state       %s%s%s\n", m.interrupted ? "INTERRUPTED (not closed cleanly)" : "closed",
                m.stop_reason.empty() ? "" : ": ", m.stop_reason.c_str());
  } else {
    std::printf("manifest    UNREADABLE: %s\n", rd.manifest_error().c_str());
  }
  std::printf("segments    %llu\n", static_cast<unsigned long long>(s.stats.segments));
  std::printf("records     %llu\n", static_cast<unsigned long long>(s.records));
  if (s.records) {
    std::printf("host span   %.6f .. %.6f s (%.3f s)\n", s.first_host.seconds(), s.last_host.seconds(),
                (s.last_host - s.first_host).seconds());
    std::printf("GPS span    %s .. %s\n", iso_gps(s.first_gps_ns).c_str(), iso_gps(s.last_gps_ns).c_str());
  }
  std::printf("sources\n");
  for (const auto& [id, src] : s.sources) {
    std::string kind;
    for (const auto& si : m.sources)
      if (si.id == id) kind = si.kind;
    std::printf("  %3u %-12s %-12s %10llu records %12llu bytes  %.3f .. %.3f s\n", id, m.source_name(id).c_str(),
                kind.c_str(), static_cast<unsigned long long>(src.records),
                static_cast<unsigned long long>(src.payload_bytes), src.first_host.seconds(), src.last_host.seconds());
    std::string types;
    for (const auto& [t, n] : src.records_by_type) types += " " + type_label(t) + "=" + std::to_string(n);
    std::printf("      types:%s\n", types.c_str());
    // Record types the source's kind does not declare (drivers/<family>/kind.cpp) are suspect.
    if (const drivers::SensorKind* k = drivers::find_kind(kind)) {
      std::string odd;
      for (const auto& [t, n] : src.records_by_type)
        if (std::none_of(k->records.begin(), k->records.end(),
                         [t = t](log::RecordType r) { return static_cast<uint16_t>(r) == t; }))
          odd += " " + type_label(t);
      if (!odd.empty()) std::printf("      not written by %s:%s\n", kind.c_str(), odd.c_str());
    }
    if (src.gaps)
      std::printf("      gaps: %llu, lost %llu records / %llu bytes\n", static_cast<unsigned long long>(src.gaps),
                  static_cast<unsigned long long>(src.gap_lost_records), static_cast<unsigned long long>(src.gap_lost_bytes));
    if (src.device_errors) std::printf("      device errors: %llu\n", static_cast<unsigned long long>(src.device_errors));
    if (src.unexplained_missing || src.sequence_backwards)
      std::printf("      SEQUENCE: %llu missing without gap record, %llu out of order\n",
                  static_cast<unsigned long long>(src.unexplained_missing),
                  static_cast<unsigned long long>(src.sequence_backwards));
  }
  for (const auto& si : m.sources)
    if (!s.sources.count(si.id)) std::printf("  %3u %-12s %-12s no records\n", si.id, si.name.c_str(), si.kind.c_str());
  std::printf("damage      %llu corrupt span(s) / %llu bytes, %llu truncated tail bytes, %llu bad segment header(s), "
              "%llu missing segment(s)\n",
              static_cast<unsigned long long>(s.stats.corrupt_spans), static_cast<unsigned long long>(s.stats.corrupt_bytes),
              static_cast<unsigned long long>(s.stats.truncated_tail_bytes),
              static_cast<unsigned long long>(s.stats.bad_segment_headers),
              static_cast<unsigned long long>(s.stats.missing_segments));
  size_t shown = 0;
  for (const auto& i : s.issues) {
    if (++shown > 20) {
      std::printf("  ... %zu more\n", s.issues.size() - 20);
      break;
    }
    std::printf("  %s:%llu +%llu  %s\n", log::segment_file_name(i.segment).c_str(),
                static_cast<unsigned long long>(i.offset), static_cast<unsigned long long>(i.bytes), i.text.c_str());
  }
  for (const auto& w : s.warnings) std::printf("warning     %s\n", w.c_str());
  std::printf("verdict     %s\n", verdict_word(s.verdict));
  for (const auto& p : s.problems) std::printf("  %s\n", p.c_str());
  return static_cast<int>(s.verdict);
}

CommandRun info_setup(CLI::App& app) {
  auto o = std::make_shared<InfoOptions>();
  app.footer(
      "Summarises run directory RUN: manifest (name, start/stop, software, host, state), sources\n"
      "with record counts per type, host and GPS time spans, gaps (records/bytes lost), sequence\n"
      "continuity, corruption and truncation found by the reader, and the verify verdict.\n"
      "Exit status as verify: 0 clean, 1 damaged but readable, 2 unreadable.");
  add_run_argument(app, o->run);
  app.add_flag("--json", o->json, "the same as one JSON object");
  return [o] { return info(*o); };
}

}  // namespace
}  // namespace trolley::logtool

TROLLEY_LOG_COMMAND("info", "summarise a run: sources, counts per type, time spans, gaps, damage",
                    trolley::logtool::info_setup);
