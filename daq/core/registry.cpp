#include "daq/core/registry.hpp"

#include <functional>
#include <map>

namespace trolley::daq {
namespace {

using Factory = std::function<std::unique_ptr<drivers::Driver>(const SensorConfig&, log::RecordSink&, std::string&)>;

const std::map<std::string, Factory>& factories() {
  static const std::map<std::string, Factory> f = [] {
    std::map<std::string, Factory> m;
    return m;
  }();
  return f;
}

}  // namespace

bool driver_available(const std::string& kind) { return factories().count(kind) != 0; }

std::unique_ptr<drivers::Driver> make_driver(const SensorConfig& sensor, log::RecordSink& sink,
                                             std::string& error) {
  const auto it = factories().find(sensor.kind);
  const std::string who = "sensor " + sensor.name + " (" + sensor.kind + ")";
  if (it == factories().end()) {
    error = who + ": no driver for this kind in this build";
    return nullptr;
  }
  std::string why;
  auto d = it->second(sensor, sink, why);
  if (!d) error = who + ": " + why;
  return d;
}

}  // namespace trolley::daq
