#pragma once
// A sensor kind, declared once in its family's folder (drivers/<family>/kind.cpp): its name, its
// configuration keys, how its driver is built, the records it writes, its counters and its
// health. The registration list (drivers/registry.hpp) names every kind; trolleyd's
// configuration, --check-config, --list-kinds, `trolleyctl status` and `trolley-log info` learn
// of a kind only from here. docs/adding-a-sensor.md walks through adding one.
#include <any>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "config/reader/reader.hpp"
#include "daq/log/records.hpp"
#include "daq/log/sink.hpp"
#include "drivers/driver.hpp"

namespace trolley::drivers {

/// What a sensor's table became after its kind read it.
struct ParsedSensor {
  /// The kind's own settings (its driver's configuration struct); only its kind reads it.
  std::any settings;
  /// Its TimeMessage records feed the clock model (the kind's `time_source` key).
  bool time_source = false;
};

/// What the daemon hands a factory.
struct BuildContext {
  uint16_t source = 0;        ///< the sensor's source id (1..N, docs/log-format.md)
  log::RecordSink& sink;      ///< where the driver pushes; outlives the driver
};

/// The DriverStatus counters a kind maintains (status displays show these).
enum class Counter : uint8_t { Records, Bytes, Errors, DecodeErrors, Reconnects };
std::string_view counter_name(Counter c);   ///< "records", "bytes", "errors", "decode_errors", "reconnects"

struct SensorKind {
  std::string_view name;        ///< the `kind` of a [[sensor]] table, the manifest's source kind
  std::string_view family;      ///< its folder under drivers/
  std::string_view summary;     ///< one line for --list-kinds
  /// Its keys beyond the common ones (name, kind, enabled, rt_priority, cpu), in the order the
  /// example configuration shows them.
  std::vector<config::Key> keys;
  std::vector<log::RecordType> records;   ///< record types it writes
  std::vector<Counter> counters;          ///< counters it maintains
  /// Health: a running sensor with no record for this long is "stale" (a few periods of its
  /// slowest record).
  double stale_after_s = 2.0;
  /// A [[sensor]] table that builds (shown by --list-kinds, built by the registry test).
  std::string_view example;
  /// Reads the kind's keys from the sensor's table (the common keys are read already); errors
  /// go to the table's error list.
  ParsedSensor (*parse)(config::Table& table) = nullptr;
  /// Builds the driver from what parse() returned; nullptr with `error` ("key: reason").
  std::unique_ptr<Driver> (*build)(const ParsedSensor& parsed, const BuildContext& ctx, std::string& error) = nullptr;
};

/// The usual factory: the kind's settings are the driver's configuration struct `Config`, checked
/// by the family's `validate(const Config&)` ("" = usable) and handed to `DriverT(Config, sink)`.
template <class Config, class DriverT>
std::unique_ptr<Driver> build_validated(const ParsedSensor& parsed, const BuildContext& ctx, std::string& error) {
  const auto& c = std::any_cast<const Config&>(parsed.settings);
  if (std::string why = validate(c); !why.empty()) {
    error = why;
    return nullptr;
  }
  return std::make_unique<DriverT>(c, ctx.sink);
}

/// "ok", "stale" (no record for stale_after_s), or the driver's own state when it is not
/// connected ("disconnected", "error", "starting").
std::string health(const SensorKind& kind, std::string_view state, double last_record_age_s);

}  // namespace trolley::drivers
