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

bool parse_u64(const std::string& s, uint64_t& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  v = std::strtoull(s.c_str(), &end, 10);
  return end && *end == '\0';
}

struct CatOptions {
  std::string run;
  bool json = false;
  std::vector<std::string> source_args, type_args;
  uint64_t limit = UINT64_MAX;
};

int cat(const CatOptions& opt) {
  const std::string& run = opt.run;
  const bool json = opt.json;
  const auto& source_args = opt.source_args;
  const auto& type_args = opt.type_args;
  const uint64_t limit = opt.limit;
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

CommandRun cat_setup(CLI::App& app) {
  auto o = std::make_shared<CatOptions>();
  app.footer(
      "Prints the records of run directory RUN in log order, one per line. Damage found while\n"
      "reading is summarised on stderr. Exit 0, or 1 if the run was damaged, 2 on bad usage or an\n"
      "unreadable run.");
  add_run_argument(app, o->run);
  app.add_option("--source", o->source_args, "only source S (numeric id or the name in the manifest); repeatable")
      ->type_name("S")
      ->allow_extra_args(false);
  app.add_option("--type", o->type_args,
                 "only type T (raw adc odometer pps time clock gap marker status config fix ..., or a numeric "
                 "code); repeatable")
      ->type_name("T")
      ->allow_extra_args(false);
  app.add_flag("--json", o->json,
               "JSON lines: {type, source, sequence, host_time_ns, gps_time_ns, flags, payload{...}, segment, "
               "offset}");
  app.add_option("--limit", o->limit, "stop after N records")->type_name("N")
      ->check(cli::Unsigned());
  return [o] { return cat(*o); };
}

}  // namespace
}  // namespace trolley::logtool

TROLLEY_LOG_COMMAND("cat", "print records (filter by --source/--type, --json for JSON lines)",
                    trolley::logtool::cat_setup);
