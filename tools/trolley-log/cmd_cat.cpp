// trolley-log cat RUN [--source S] [--type T] [--json] [--limit N]: prints records in log order.
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "daq/log/reader.hpp"
#include "daq/log/record_json.hpp"
#include "tools/trolley-log/command.hpp"

namespace trolley::logtool {
namespace {

constexpr const char* kHelp =
    "usage: trolley-log cat RUN [--source S] [--type T] [--json] [--limit N]\n"
    "Prints the records of run directory RUN in log order, one per line.\n"
    "  --source S  only source S (numeric id or the name in the manifest); repeatable\n"
    "  --type T    only type T (raw adc odometer pps time clock gap marker status config fix ...,\n"
    "              or a numeric code); repeatable\n"
    "  --json      JSON lines: {type, source, sequence, host_time_ns, gps_time_ns, flags,\n"
    "              payload{...}, segment, offset}\n"
    "  --limit N   stop after N records\n"
    "Damage found while reading is summarised on stderr. Exit 0, or 1 if the run was damaged,\n"
    "2 on bad usage or an unreadable run.\n";

bool parse_u64(const std::string& s, uint64_t& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  v = std::strtoull(s.c_str(), &end, 10);
  return end && *end == '\0';
}

int cat(const std::vector<std::string>& args) {
  std::string run;
  bool json = false;
  std::vector<std::string> source_args, type_args;
  uint64_t limit = UINT64_MAX;
  for (size_t i = 0; i < args.size(); ++i) {
    const auto& a = args[i];
    auto value = [&](const char* opt) -> std::optional<std::string> {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "trolley-log cat: %s needs a value\n", opt);
        return std::nullopt;
      }
      return args[++i];
    };
    if (a == "--help" || a == "-h") {
      std::fputs(kHelp, stdout);
      return 0;
    } else if (a == "--json") {
      json = true;
    } else if (a == "--source" || a == "--type" || a == "--limit") {
      auto v = value(a.c_str());
      if (!v) return 2;
      if (a == "--source") source_args.push_back(*v);
      else if (a == "--type") type_args.push_back(*v);
      else if (!parse_u64(*v, limit)) {
        std::fprintf(stderr, "trolley-log cat: --limit: not a number: %s\n", v->c_str());
        return 2;
      }
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "trolley-log cat: unknown option %s\n%s", a.c_str(), kHelp);
      return 2;
    } else if (run.empty()) {
      run = a;
    } else {
      std::fprintf(stderr, "trolley-log cat: one run directory only\n");
      return 2;
    }
  }
  if (run.empty()) {
    std::fputs(kHelp, stderr);
    return 2;
  }
  log::RunReader rd;
  std::string err;
  if (!rd.open(run, err)) {
    std::fprintf(stderr, "trolley-log cat: %s\n", err.c_str());
    return 2;
  }
  std::vector<uint16_t> sources;
  for (const auto& s : source_args) {
    uint64_t id = 0;
    if (parse_u64(s, id) && id <= 0xFFFF) {
      sources.push_back(static_cast<uint16_t>(id));
      continue;
    }
    bool found = false;
    for (const auto& si : rd.manifest().sources)
      if (si.name == s) {
        sources.push_back(si.id);
        found = true;
      }
    if (!found) {
      std::fprintf(stderr, "trolley-log cat: --source: no source named '%s' in the manifest\n", s.c_str());
      return 2;
    }
  }
  std::vector<uint16_t> types;
  for (const auto& t : type_args) {
    uint64_t code = 0;
    if (auto rt = log::type_from_name(t)) types.push_back(static_cast<uint16_t>(*rt));
    else if (parse_u64(t, code) && code <= 0xFFFF) types.push_back(static_cast<uint16_t>(code));
    else {
      std::fprintf(stderr, "trolley-log cat: --type: unknown type '%s'\n", t.c_str());
      return 2;
    }
  }
  auto wanted = [](const std::vector<uint16_t>& set, uint16_t v) {
    if (set.empty()) return true;
    for (auto x : set)
      if (x == v) return true;
    return false;
  };
  log::RecordView v;
  uint64_t printed = 0;
  while (printed < limit && rd.next(v)) {
    if (!wanted(sources, v.header.source) || !wanted(types, static_cast<uint16_t>(v.header.type))) continue;
    auto j = log::record_to_json(v.header, v.payload);
    if (json) {
      j["segment"] = v.segment;
      j["offset"] = v.offset;
      std::printf("%s\n", j.dump().c_str());
    } else {
      const auto& h = v.header;
      char gps[32] = "-";
      if (h.gps_time_ns != kUnknownTimeNs) std::snprintf(gps, sizeof gps, "%lld", static_cast<long long>(h.gps_time_ns));
      std::printf("%u:%llu %s src=%u seq=%llu host=%lld gps=%s flags=0x%x %s\n", v.segment,
                  static_cast<unsigned long long>(v.offset), j["type"].get<std::string>().c_str(), h.source,
                  static_cast<unsigned long long>(h.sequence), static_cast<long long>(h.host_time.ns()), gps, h.flags,
                  j["payload"].dump().c_str());
    }
    ++printed;
  }
  const auto st = rd.stats();
  if (!st.clean()) {
    std::fprintf(stderr,
                 "trolley-log cat: damage: %llu corrupt span(s) (%llu bytes), %llu truncated tail bytes, %llu bad "
                 "segment header(s), %llu missing segment(s)\n",
                 static_cast<unsigned long long>(st.corrupt_spans), static_cast<unsigned long long>(st.corrupt_bytes),
                 static_cast<unsigned long long>(st.truncated_tail_bytes),
                 static_cast<unsigned long long>(st.bad_segment_headers),
                 static_cast<unsigned long long>(st.missing_segments));
    return 1;
  }
  return 0;
}

}  // namespace
}  // namespace trolley::logtool

TROLLEY_LOG_COMMAND("cat", "print records (filter by --source/--type, --json for JSON lines)", trolley::logtool::cat);
