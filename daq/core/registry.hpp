#pragma once
// Builds a configured sensor's driver through its kind (drivers/kind.hpp); every registered kind
// is part of every build.
#include <memory>
#include <string>

#include "daq/core/config.hpp"
#include "daq/log/sink.hpp"
#include "drivers/driver.hpp"

namespace trolley::daq {

/// Builds the driver for `sensor`; nullptr with `error` ("sensor gps0 (nmea-gps, line 12): reason").
/// The sink must outlive the driver.
/// `source` is the sensor's source id (the NMEA driver names itself in TimeMessage records).
std::unique_ptr<drivers::Driver> make_driver(const SensorConfig& sensor, uint16_t source, log::RecordSink& sink,
                                             std::string& error);

}  // namespace trolley::daq
