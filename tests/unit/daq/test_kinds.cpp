// Sensor kinds: every registered kind builds from its own example table, --list-kinds shows
// every kind with every key, and the shipped example configuration documents every kind.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

#include "daq/core/config.hpp"
#include "daq/core/proxy_sink.hpp"
#include "daq/core/registry.hpp"
#include "drivers/kinds/kinds.hpp"

using namespace trolley;

namespace {
std::string joined(const std::vector<std::string>& errors) {
  std::string s;
  for (const auto& e : errors) s += e + "\n";
  return s;
}
}  // namespace

TEST(SensorKinds, EveryRegisteredKindBuildsFromItsExample) {
  ASSERT_GE(drivers::sensor_kinds().size(), 6u);
  std::set<std::string_view> names;
  for (const drivers::SensorKind* k : drivers::sensor_kinds()) {
    SCOPED_TRACE(std::string(k->name));
    EXPECT_TRUE(names.insert(k->name).second) << "registered twice";
    EXPECT_FALSE(k->records.empty());
    EXPECT_FALSE(k->counters.empty());
    EXPECT_GT(k->stale_after_s, 0.0);
    std::vector<std::string> errors;
    auto cfg = daq::parse_config(k->example, "example.toml", errors);
    ASSERT_TRUE(cfg) << joined(errors);
    ASSERT_EQ(cfg->sensors.size(), 1u);
    EXPECT_EQ(cfg->sensors[0].kind, k);
    daq::ProxySink sink;
    std::string error;
    auto d = daq::make_driver(cfg->sensors[0], 1, sink, error);
    EXPECT_TRUE(d) << error;
    // The example uses only keys the kind declares (or the common ones).
    std::set<std::string> declared;
    for (const auto& key : k->keys) declared.insert(key.name);
    for (const auto& key : drivers::common_sensor_keys().all()) declared.insert(key.name);
    auto doc = toml::parse(k->example);
    for (auto&& [key, v] : *doc["sensor"][0].as_table()) EXPECT_TRUE(declared.count(std::string(key.str()))) << key.str();
  }
}

TEST(SensorKinds, ListKindsShowsEveryKindAndKey) {
  const std::string text = drivers::describe_kinds();
  for (const drivers::SensorKind* k : drivers::sensor_kinds()) {
    const size_t at = text.find("\n" + std::string(k->name) + " (drivers/" + std::string(k->family) + "): ");
    ASSERT_NE(at, std::string::npos) << k->name;
    const size_t next = text.find("\n\n", at + 1);
    const std::string section = text.substr(at, next == std::string::npos ? std::string::npos : next - at);
    for (const auto& key : k->keys) {
      EXPECT_NE(section.find("\n    " + key.name + " "), std::string::npos) << k->name << ": " << key.name;
    }
  }
  // One key in full: its type, unit, range and default, and its text on the next line.
  EXPECT_NE(text.find("    rate_hz              number [Hz], 5..1000, default 20\n"
                      "                         scans per second\n"),
            std::string::npos)
      << text;
}

TEST(SensorKinds, ExampleConfigurationNamesEveryKind) {
  std::ifstream in("config/trolleyd.example.toml");
  std::stringstream s;
  s << in.rdbuf();
  for (const drivers::SensorKind* k : drivers::sensor_kinds())
    EXPECT_NE(s.str().find("kind = \"" + std::string(k->name) + "\""), std::string::npos) << k->name;
}
