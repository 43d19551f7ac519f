#pragma once
// The driver registry: sensor `kind` -> a factory that maps the parsed SensorConfig onto the
// driver's own configuration struct and builds the driver around the sink it will push into.
// Kinds whose driver module is not part of this build are known to the configuration parser
// (so configuration files stay portable) but fail at start with a clear message.
#include <memory>
#include <string>

#include "daq/core/config.hpp"
#include "daq/log/sink.hpp"
#include "drivers/driver.hpp"

namespace trolley::daq {

/// True when this build can run sensors of `kind`.
bool driver_available(const std::string& kind);

/// Builds the driver for `sensor`; nullptr with `error` ("sensor gps0 (nmea-gps): reason").
/// The sink must outlive the driver.
/// `source` is the sensor's source id (the NMEA driver names itself in TimeMessage records).
std::unique_ptr<drivers::Driver> make_driver(const SensorConfig& sensor, uint16_t source, log::RecordSink& sink,
                                             std::string& error);

}  // namespace trolley::daq
