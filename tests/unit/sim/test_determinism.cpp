// Determinism: one scenario and seed give byte-identical event streams, truth CSVs and run
// directories (every file); another seed gives different bytes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <unistd.h>

#include "tools/trolley-sim/model/events.hpp"
#include "tools/trolley-sim/model/logsynth.hpp"
#include "tools/trolley-sim/model/truth.hpp"

namespace trolley::sim {
namespace {

namespace fs = std::filesystem;

Scenario short_scenario() {
  std::string err;
  auto sc = load_scenario("config/scenarios/short-gps.toml", err);
  EXPECT_TRUE(sc) << err;
  Scenario s = sc.value_or(Scenario{});
  // A minute is enough to exercise every model.
  s.motion.segments = {{MotionSegment::Stop, 5.0, 0, 0}, {MotionSegment::Walk, 0, 80.0, 1.5}};
  s.faults.nmea_bad_checksum = 0.02;
  s.faults.nmea_garbage_per_s = 0.05;
  return s;
}

// Every event serialised to bytes.
std::string event_bytes(const Scenario& sc, uint64_t seed) {
  Simulation sim(sc, seed, kLogHostOrigin);
  std::ostringstream o;
  Event ev;
  while (sim.next(ev)) {
    o << ev.index() << ' ' << event_time(ev).ns() << ' ';
    if (auto* n = std::get_if<NmeaOut>(&ev)) o << n->bytes;
    if (auto* p = std::get_if<PpsOut>(&ev)) o << p->t_gps.ns() << ' ' << p->sequence;
    if (auto* a = std::get_if<AdcOut>(&ev))
      for (double v : a->volts) o.write(reinterpret_cast<const char*>(&v), sizeof v);
    if (auto* c = std::get_if<OdoOut>(&ev))
      for (auto& w : c->counts) o << w.forward << ',' << w.backward << ' ';
    o << '\n';
  }
  return o.str();
}

std::map<std::string, std::string> dir_files(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::ifstream f(e.path(), std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    out[e.path().filename().string()] = ss.str();
  }
  return out;
}

fs::path temp_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("trolley-sim-test-" + std::to_string(::getpid()) + "-" + name);
  fs::remove_all(p);
  return p;
}

TEST(SimDeterminism, EventStreamsRepeatPerSeed) {
  const Scenario sc = short_scenario();
  const std::string a = event_bytes(sc, 42), b = event_bytes(sc, 42), c = event_bytes(sc, 43);
  EXPECT_GT(a.size(), 100000u);
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a == c);
}

TEST(SimDeterminism, TruthCsvRepeatsPerSeed) {
  const Scenario sc = short_scenario();
  std::ostringstream a, b, c;
  std::string err;
  ASSERT_TRUE(write_truth_csv(sc, 5, a, err)) << err;
  ASSERT_TRUE(write_truth_csv(sc, 5, b, err)) << err;
  ASSERT_TRUE(write_truth_csv(sc, 6, c, err)) << err;
  EXPECT_TRUE(a.str() == b.str());
  EXPECT_FALSE(a.str() == c.str());  // the seeded track errors differ
}

TEST(SimDeterminism, RunDirectoriesAreByteIdenticalPerSeed) {
  const Scenario sc = short_scenario();
  const fs::path d1 = temp_dir("a"), d2 = temp_dir("b"), d3 = temp_dir("c");
  LogStats st;
  std::string err;
  ASSERT_TRUE(synthesize_log(sc, 9, d1, st, err)) << err;
  ASSERT_TRUE(synthesize_log(sc, 9, d2, st, err)) << err;
  ASSERT_TRUE(synthesize_log(sc, 10, d3, st, err)) << err;
  const auto f1 = dir_files(d1), f2 = dir_files(d2), f3 = dir_files(d3);
  ASSERT_GE(f1.size(), 2u);  // manifest.json + at least one segment
  ASSERT_EQ(f1.size(), f2.size());
  for (const auto& [name, bytes] : f1) {
    ASSERT_TRUE(f2.count(name)) << name;
    EXPECT_TRUE(bytes == f2.at(name)) << name << " differs between two runs with one seed";
  }
  EXPECT_FALSE(f1.at("segment-000000.trl") == f3.at("segment-000000.trl"));
  fs::remove_all(d1);
  fs::remove_all(d2);
  fs::remove_all(d3);
}

}  // namespace
}  // namespace trolley::sim
