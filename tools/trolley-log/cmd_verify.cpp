// trolley-log verify RUN: reads every record of a run and checks it. Exit 0 clean, 1 damaged but
// readable, 2 unreadable (see daq/log/summary.hpp for what counts as damage).
#include <cstdio>
#include <string>
#include <vector>

#include "daq/log/summary.hpp"
#include "tools/trolley-log/command.hpp"

namespace trolley::logtool {
namespace {

constexpr const char* kHelp =
    "usage: trolley-log verify RUN [--quiet] [--json]\n"
    "Reads every record of the run directory RUN, verifies every CRC, the segment headers, the\n"
    "manifest, per-source sequence continuity (jumps must be explained by gap records) and the\n"
    "record counts the manifest lists for a closed run.\n"
    "  --quiet   print nothing, only set the exit code\n"
    "  --json    print the result as one JSON object\n"
    "exit status: 0 clean, 1 damaged but readable, 2 unreadable (or bad usage)\n";

int verify(const std::vector<std::string>& args) {
  std::string run;
  bool quiet = false, json = false;
  for (const auto& a : args) {
    if (a == "--help" || a == "-h") {
      std::fputs(kHelp, stdout);
      return 0;
    }
    if (a == "--quiet" || a == "-q") quiet = true;
    else if (a == "--json") json = true;
    else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "trolley-log verify: unknown option %s\n%s", a.c_str(), kHelp);
      return 2;
    } else if (run.empty()) run = a;
    else {
      std::fprintf(stderr, "trolley-log verify: one run directory only\n");
      return 2;
    }
  }
  if (run.empty()) {
    std::fputs(kHelp, stderr);
    return 2;
  }
  const auto s = log::summarize_run(run);
  const char* word = s.verdict == log::Verdict::Clean ? "clean" : s.verdict == log::Verdict::Damaged ? "damaged" : "unreadable";
  if (json) {
    nlohmann::ordered_json j;
    j["run"] = run;
    j["verdict"] = word;
    j["good_records"] = s.stats.good_records;
    j["segments"] = s.stats.segments;
    j["corrupt_spans"] = s.stats.corrupt_spans;
    j["corrupt_bytes"] = s.stats.corrupt_bytes;
    j["truncated_tail_bytes"] = s.stats.truncated_tail_bytes;
    j["missing_segments"] = s.stats.missing_segments;
    j["problems"] = s.problems;
    j["warnings"] = s.warnings;
    std::printf("%s\n", j.dump().c_str());
  } else if (!quiet) {
    std::printf("%s: %s (%llu good records in %llu segments)\n", run.c_str(), word,
                static_cast<unsigned long long>(s.stats.good_records), static_cast<unsigned long long>(s.stats.segments));
    for (const auto& p : s.problems) std::printf("  problem: %s\n", p.c_str());
    for (const auto& w : s.warnings) std::printf("  warning: %s\n", w.c_str());
  }
  return static_cast<int>(s.verdict);
}

}  // namespace
}  // namespace trolley::logtool

TROLLEY_LOG_COMMAND("verify", "check a run: exit 0 clean, 1 damaged but readable, 2 unreadable",
                    trolley::logtool::verify);
