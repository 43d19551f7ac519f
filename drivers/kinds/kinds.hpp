#pragma once
// What all sensor kinds share: look-up by name over the registration list (drivers/registry.hpp,
// one line per kind), the keys every [[sensor]] table has besides its kind's, and the text of
// `trolleyd --list-kinds`.
#include <string>
#include <string_view>
#include <vector>

#include "config/reader/reader.hpp"
#include "drivers/kind.hpp"
#include "drivers/registry.hpp"

namespace trolley::drivers {

/// The kind called `name`; nullptr when there is none.
const SensorKind* find_kind(std::string_view name);
/// "nmea-gps, adc-modbus, ..." (for error messages).
std::string kind_names();

/// The keys of every [[sensor]] table, read by the daemon before the kind reads its own.
struct CommonSensorKeys {
  config::Key name, kind, enabled, rt_priority, cpu;
  std::vector<config::Key> all() const { return {name, kind, enabled, rt_priority, cpu}; }
};
const CommonSensorKeys& common_sensor_keys();

/// `trolleyd --list-kinds`: the common keys, then every kind with its keys (type, unit,
/// default, range, documentation), records, counters, health and example table.
std::string describe_kinds();

}  // namespace trolley::drivers
