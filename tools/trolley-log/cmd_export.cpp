// trolley-log export RUN --type T [--csv|--json] [--source S] [-o FILE]: one record type as a
// table. CSV columns: host_time_ns, gps_time_ns (empty when unknown), source, sequence, flags,
// then the payload fields flattened (arrays become name0, name1, ...; e.g. adc: scan_duration_ns,
// raw0.., volts0..). The columns come from the first record exported; a later record with a
// different field set fills the known columns and is counted on stderr.
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "daq/log/reader.hpp"
#include "daq/log/record_json.hpp"
#include "tools/trolley-log/command.hpp"
#include "tools/trolley-log/timing_retime.hpp"

namespace trolley::logtool {
namespace {

struct ExportOptions {
  std::string run, type_arg, source_arg, out_path;
  bool json = false, retime = false;
};

int export_cmd(const ExportOptions& args) {
  const std::string &run = args.run, &type_arg = args.type_arg, &source_arg = args.source_arg, &out_path = args.out_path;
  const bool json = args.json, retime = args.retime;
  uint16_t type = 0;
  if (auto rt = log::type_from_name(type_arg)) {
    type = static_cast<uint16_t>(*rt);
  } else {
    char* end = nullptr;
    const unsigned long code = std::strtoul(type_arg.c_str(), &end, 10);
    if (!end || *end || code > 0xFFFF) {
      std::fprintf(stderr, "trolley-log export: --type: unknown type '%s'\n", type_arg.c_str());
      return 2;
    }
    type = static_cast<uint16_t>(code);
  }
  log::RunReader rd;
  std::string err;
  if (!rd.open(run, err)) {
    std::fprintf(stderr, "trolley-log export: %s\n", err.c_str());
    return 2;
  }
  std::optional<uint16_t> source;
  if (!source_arg.empty()) {
    char* end = nullptr;
    const unsigned long id = std::strtoul(source_arg.c_str(), &end, 10);
    if (end && !*end && id <= 0xFFFF) source = static_cast<uint16_t>(id);
    for (const auto& si : rd.manifest().sources)
      if (!source && si.name == source_arg) source = si.id;
    if (!source) {
      std::fprintf(stderr, "trolley-log export: --source: no source '%s'\n", source_arg.c_str());
      return 2;
    }
  }
  timing::OfflineTimeline timeline;
  if (retime && !load_run_timeline(run, timeline, err)) {
    std::fprintf(stderr, "trolley-log export: --retime: %s\n", err.c_str());
    return 2;
  }
  FILE* out = stdout;
  if (!out_path.empty() && !(out = std::fopen(out_path.c_str(), "w"))) {
    std::fprintf(stderr, "trolley-log export: %s: cannot open for writing\n", out_path.c_str());
    return 2;
  }
  std::vector<std::string> columns;
  std::map<std::string, size_t> column_index;
  uint64_t rows = 0, mismatched = 0;
  log::RecordView v;
  std::vector<std::pair<std::string, nlohmann::ordered_json>> fields;
  std::vector<std::string> cells;
  while (rd.next(v)) {
    const auto& h = v.header;
    if (static_cast<uint16_t>(h.type) != type || (source && h.source != *source)) continue;
    fields.clear();
    fields.emplace_back("host_time_ns", h.host_time.ns());
    fields.emplace_back("gps_time_ns", h.gps_time_ns == kUnknownTimeNs ? nlohmann::ordered_json(nullptr)
                                                                      : nlohmann::ordered_json(h.gps_time_ns));
    fields.emplace_back("source", h.source);
    fields.emplace_back("sequence", h.sequence);
    fields.emplace_back("flags", h.flags);
    if (retime) {
      const auto o = timeline.at(h.host_time);
      const auto opt = [&](int64_t ns) { return o ? nlohmann::ordered_json(ns) : nlohmann::ordered_json(nullptr); };
      fields.emplace_back("gps_retimed_ns", opt(o ? o->gps.ns() : 0));
      fields.emplace_back("gps_retimed_sigma_ns", opt(o ? o->sigma.ns() : 0));
      fields.emplace_back("gps_retimed_bound_ns", opt(o ? o->bound.ns() : 0));
    }
    log::flatten_json(log::payload_to_json(h.type, v.payload), "", fields);
    if (json) {
      nlohmann::ordered_json j;
      for (auto& [k, val] : fields) j[k] = val;
      std::fprintf(out, "%s\n", j.dump().c_str());
      ++rows;
      continue;
    }
    if (columns.empty()) {
      for (const auto& f : fields) {
        column_index[f.first] = columns.size();
        columns.push_back(f.first);
      }
      for (size_t c = 0; c < columns.size(); ++c)
        std::fprintf(out, "%s%s", c ? "," : "", log::csv_field(columns[c]).c_str());
      std::fputc('\n', out);
    }
    cells.assign(columns.size(), std::string());
    bool mismatch = fields.size() != columns.size();
    for (const auto& [k, val] : fields) {
      const auto it = column_index.find(k);
      if (it == column_index.end()) {
        mismatch = true;
        continue;
      }
      cells[it->second] = log::csv_value(val);
    }
    if (mismatch) ++mismatched;
    for (size_t c = 0; c < cells.size(); ++c) std::fprintf(out, "%s%s", c ? "," : "", cells[c].c_str());
    std::fputc('\n', out);
    ++rows;
  }
  if (out != stdout) std::fclose(out);
  if (mismatched)
    std::fprintf(stderr, "trolley-log export: %llu record(s) had a different field set than the first (columns kept)\n",
                 static_cast<unsigned long long>(mismatched));
  const auto st = rd.stats();
  std::fprintf(stderr, "trolley-log export: %llu %s record(s)\n", static_cast<unsigned long long>(rows),
               std::string(log::type_name(static_cast<log::RecordType>(type))).c_str());
  if (!st.clean()) {
    std::fprintf(stderr, "trolley-log export: the run is damaged (%llu corrupt spans, %llu truncated bytes); see verify\n",
                 static_cast<unsigned long long>(st.corrupt_spans), static_cast<unsigned long long>(st.truncated_tail_bytes));
    return 1;
  }
  return 0;
}

CommandRun export_setup(CLI::App& app) {
  auto o = std::make_shared<ExportOptions>();
  app.footer(
      "Exports all records of type T of run directory RUN. Exit 0, 1 if the run was damaged (the\n"
      "readable records are still exported), 2 on bad usage.");
  add_run_argument(app, o->run);
  app.add_option("--type", o->type_arg,
                 "record type: raw adc odometer pps time clock gap marker status config fix, or a numeric code")
      ->required()
      ->type_name("T");
  auto* csv = app.add_flag_callback("--csv", [o] { o->json = false; },
                                    "CSV with a header line (default): host_time_ns,gps_time_ns,source,sequence,"
                                    "flags, then the payload fields (adc: scan_duration_ns,raw0..,volts0..)");
  auto* json = app.add_flag("--json", o->json, "JSON lines with the same flattened fields");
  csv->excludes(json);
  app.add_option("--source", o->source_arg, "only source S (numeric id or manifest name)")->type_name("S");
  app.add_option("-o", o->out_path, "write to FILE instead of stdout")->type_name("FILE");
  app.add_flag("--retime", o->retime,
               "add gps_retimed_ns, gps_retimed_sigma_ns, gps_retimed_bound_ns: the offline two-sided re-timing "
               "of `trolley-log timing` (empty when unknown)");
  return [o] { return export_cmd(*o); };
}

}  // namespace
}  // namespace trolley::logtool

TROLLEY_LOG_COMMAND("export", "export one record type as CSV (--csv) or JSON lines (--json)",
                    trolley::logtool::export_setup);
