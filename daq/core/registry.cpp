#include "daq/core/registry.hpp"

namespace trolley::daq {

std::unique_ptr<drivers::Driver> make_driver(const SensorConfig& sensor, uint16_t source, log::RecordSink& sink,
                                             std::string& error) {
  std::string why;
  auto d = sensor.kind->build(sensor.parsed, drivers::BuildContext{source, sink}, why);
  if (!d) {
    error = "sensor " + sensor.name + " (" + std::string(sensor.kind->name) + ", line " + std::to_string(sensor.line) +
            "): " + why;
  }
  return d;
}

}  // namespace trolley::daq
