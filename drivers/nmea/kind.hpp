#pragma once
// The nmea-gps sensor kind (an NMEA 0183 receiver on a serial line or TCP). See drivers/kind.hpp.
#include <optional>

#include "drivers/io/serial.hpp"
#include "drivers/io/tcp.hpp"
#include "drivers/kind.hpp"

namespace trolley::nmea {

/// What nmea-gps reads from its table (ParsedSensor::settings).
struct NmeaSettings {
  std::optional<io::SerialConfig> serial;   ///< transport = "serial"
  std::optional<io::TcpConfig> tcp;         ///< transport = "tcp"
};

const drivers::SensorKind& nmea_gps_kind();

}  // namespace trolley::nmea
