#include "drivers/adc/kind.hpp"

#include <set>

#include "drivers/io/settings.hpp"

namespace trolley::adc {
namespace {

using config::Key;
namespace unit = config::unit;

// The scan rate bounds are adc::validate()'s: below 5 Hz the inclinometer's dynamics are not
// sampled, above 1000 Hz a Modbus module cannot answer.
const Key kRate = Key::number("rate_hz", unit::hz).range(5, 1000).def(20.0).doc("scans per second");

// Channel fields (one table per channel in `channels`).
const Key kName = Key::string("name").need().doc("channel name, [A-Za-z0-9._-], unique");
const Key kAddress = Key::integer("address").range(0, 65535).doc("register address (Modbus) or scan index (IIO); default: its index");
const Key kFunction = Key::integer("function").range(3, 4).def(int64_t{4}).doc("Modbus function: 3 holding or 4 input registers");
const Key kRawMin = Key::number("raw_min", unit::counts).range(-2147483648.0, 4294967295.0).def(0.0).doc("converter counts at volts_min");
const Key kRawMax = Key::number("raw_max", unit::counts).range(-2147483648.0, 4294967295.0).def(65535.0).doc("converter counts at volts_max");
const Key kVoltsMin = Key::number("volts_min", unit::volt).range(-1000, 1000).def(-5.0).doc("volts at raw_min");
const Key kVoltsMax = Key::number("volts_max", unit::volt).range(-1000, 1000).def(5.0).doc("volts at raw_max");
const Key kIioChannel = Key::string("iio_channel").doc("sysfs channel name; default in_voltage<index>");

const char* const kChannelsDoc =
    "channels; default: the eight of drivers/adc/README.md (incl_cross, incl_long, gauge_left, gauge_right, "
    "pt100_box, pt100_ambient, ref_4v8, ground at 0..7)";
const Key kModbusChannels = Key::tables("channels").items(1, 32).doc(kChannelsDoc).with_fields(
    {kName, kAddress, kFunction, kRawMin, kRawMax, kVoltsMin, kVoltsMax});
const Key kIioChannels = Key::tables("channels").items(1, 32).doc(kChannelsDoc).with_fields({kName, kAddress, kIioChannel});
const Key kDevice = Key::string("device").need().doc("IIO device: name below /sys/bus/iio/devices (iio:device0) or a path");

/// Reads `channels`: name (checked, unique) and address, then `per_channel` for the rest.
template <class F>
void read_channels(config::Table& t, const Key& key, F&& per_channel) {
  std::set<std::string> names;
  t.tables(key, [&](config::Table& ct, size_t i) {
    std::string name;
    if (ct.get(kName, name)) {
      if (!config::is_plain_name(name)) ct.error("name", "must match [A-Za-z0-9._-]{1,64}");
      else if (!names.insert(name).second) ct.error("name", "duplicate channel name");
    }
    int64_t address = static_cast<int64_t>(i);
    ct.get(kAddress, address);
    per_channel(ct, i, name, address);
  });
}

drivers::ParsedSensor parse_modbus(config::Table& t) {
  AdcConfig c;
  c.backend = AdcConfig::Backend::Modbus;
  c.modbus = io::read_modbus(t);
  t.get(kRate, c.rate_hz);
  if (t.has("channels")) {
    c.channels.clear();
    read_channels(t, kModbusChannels, [&](config::Table& ct, size_t, const std::string& name, int64_t address) {
      ModbusChannel m;
      m.name = name;
      m.address = static_cast<uint16_t>(address);
      double raw_min = 0, raw_max = 0;
      ct.get(kFunction, m.function_code);
      ct.get(kRawMin, raw_min);
      ct.get(kRawMax, raw_max);
      ct.get(kVoltsMin, m.volts_min);
      ct.get(kVoltsMax, m.volts_max);
      if (raw_min == raw_max) ct.error("raw_max", "must differ from raw_min");
      m.raw_min = static_cast<int32_t>(raw_min);
      m.raw_max = static_cast<int32_t>(raw_max);
      m.is_signed = raw_min < 0;
      c.channels.push_back(m);
    });
  }
  drivers::ParsedSensor p;
  p.settings = std::move(c);
  return p;
}

drivers::ParsedSensor parse_iio(config::Table& t) {
  AdcConfig c;
  c.backend = AdcConfig::Backend::Iio;
  std::string dev;
  t.get(kDevice, dev);
  std::string name = dev;
  if (const auto slash = dev.rfind('/'); slash != std::string::npos) name = dev.substr(slash + 1);
  c.iio.device = dev.find('/') == std::string::npos ? "/dev/" + dev : dev;
  c.iio.sysfs_dir = "/sys/bus/iio/devices/" + name;
  t.get(kRate, c.rate_hz);
  c.iio.channels.clear();
  if (t.has("channels")) {
    read_channels(t, kIioChannels, [&](config::Table& ct, size_t i, const std::string&, int64_t) {
      std::string channel = "in_voltage" + std::to_string(i);
      ct.get(kIioChannel, channel);
      c.iio.channels.push_back(channel);
    });
  } else {
    for (size_t i = 0; i < c.channels.size(); ++i) c.iio.channels.push_back("in_voltage" + std::to_string(i));
  }
  drivers::ParsedSensor p;
  p.settings = std::move(c);
  return p;
}

const std::vector<log::RecordType> kRecords = {log::RecordType::AdcFrame, log::RecordType::DeviceStatus};
const std::vector<drivers::Counter> kCounters = {drivers::Counter::Records, drivers::Counter::Errors,
                                                 drivers::Counter::Reconnects};
// At the lowest rate (5 Hz) one second holds five scans: a second without one is a stall.
constexpr double kStaleAfterS = 1.0;

}  // namespace

const drivers::SensorKind& adc_modbus_kind() {
  static const drivers::SensorKind k{
      .name = "adc-modbus",
      .family = "adc",
      .summary = "analogue inputs of a Modbus module (ADAM-6017 style), one AdcFrame per scan",
      .keys = [] {
        std::vector<Key> v = io::modbus_keys();
        v.push_back(kRate);
        v.push_back(kModbusChannels);
        return v;
      }(),
      .records = kRecords,
      .counters = kCounters,
      .stale_after_s = kStaleAfterS,
      .example = "[[sensor]]\n"
                 "name = \"adc\"\n"
                 "kind = \"adc-modbus\"\n"
                 "transport = \"tcp\"\n"
                 "host = \"192.168.1.20\"\n"
                 "port = 502\n"
                 "unit_id = 1\n"
                 "rate_hz = 20\n",
      .parse = parse_modbus,
      .build = drivers::build_validated<AdcConfig, AdcDriver>,
  };
  return k;
}

const drivers::SensorKind& adc_iio_kind() {
  static const drivers::SensorKind k{
      .name = "adc-iio",
      .family = "adc",
      .summary = "a Linux IIO buffered converter, one AdcFrame per scan",
      .keys = {kDevice, kRate, kIioChannels},
      .records = kRecords,
      .counters = kCounters,
      .stale_after_s = kStaleAfterS,
      .example = "[[sensor]]\n"
                 "name = \"adc\"\n"
                 "kind = \"adc-iio\"\n"
                 "device = \"iio:device0\"\n"
                 "rate_hz = 100\n"
                 "channels = [ { name = \"incl_cross\", address = 0 } ]\n",
      .parse = parse_iio,
      .build = drivers::build_validated<AdcConfig, AdcDriver>,
  };
  return k;
}

}  // namespace trolley::adc
