#include "daq/core/registry.hpp"

#include <functional>
#include <map>

#if TROLLEY_HAVE_IO
#include "drivers/io/serial.hpp"
#include "drivers/io/tcp.hpp"
#include "drivers/io/modbus.hpp"
#endif
#if TROLLEY_HAVE_NMEA
#include "drivers/nmea/nmea_driver.hpp"
#endif
#if TROLLEY_HAVE_ADC
#include "drivers/adc/adc.hpp"
#endif
#if TROLLEY_HAVE_ODOMETER
#include "drivers/odometer/odometer.hpp"
#endif

namespace trolley::daq {
namespace {

using Factory = std::function<std::unique_ptr<drivers::Driver>(const SensorConfig&, uint16_t source,
                                                               log::RecordSink&, std::string&)>;

#if TROLLEY_HAVE_IO
io::SerialConfig serial_of(const SerialSettings& s) {
  io::SerialConfig c;
  c.path = s.device;
  c.baud = static_cast<uint32_t>(s.baud);
  c.data_bits = static_cast<uint8_t>(s.data_bits);
  c.parity = s.parity == 'E' ? io::Parity::Even : s.parity == 'O' ? io::Parity::Odd : io::Parity::None;
  c.stop_bits = static_cast<uint8_t>(s.stop_bits);
  c.rs485.enabled = s.rs485;
  return c;
}

io::ModbusConfig modbus_of(const Transport& t) {
  io::ModbusConfig m;
  if (t.kind == Transport::Kind::ModbusRtu) {
    m.transport = io::ModbusConfig::Transport::Rtu;
    m.device = t.serial.device;
    m.baud = static_cast<uint32_t>(t.serial.baud);
    m.parity = t.serial.parity;
    m.data_bits = static_cast<uint8_t>(t.serial.data_bits);
    m.stop_bits = static_cast<uint8_t>(t.serial.stop_bits);
    m.rs485 = t.serial.rs485;
  } else {
    m.transport = io::ModbusConfig::Transport::Tcp;
    m.host = t.tcp.host;
    m.port = static_cast<uint16_t>(t.tcp.port);
  }
  m.slave = t.unit_id;
  m.response_timeout = t.response_timeout;
  m.retries = static_cast<uint32_t>(t.retries);
  return m;
}
#endif

#if TROLLEY_HAVE_NMEA && TROLLEY_HAVE_IO
/// The NMEA driver codes against a ByteStream it does not own: this owns both.
class NmeaSensor final : public drivers::Driver {
 public:
  NmeaSensor(std::unique_ptr<io::ByteStream> stream, log::RecordSink& sink, nmea::NmeaDriverConfig cfg)
      : stream_(std::move(stream)), driver_(*stream_, sink, std::move(cfg)) {}
  void run(std::stop_token stop) override { driver_.run(stop); }
  drivers::DriverStatus status() const override { return driver_.status(); }

 private:
  std::unique_ptr<io::ByteStream> stream_;
  nmea::NmeaDriver driver_;
};

std::unique_ptr<drivers::Driver> make_nmea(const SensorConfig& s, uint16_t source, log::RecordSink& sink,
                                           std::string&) {
  nmea::NmeaDriverConfig c;
  c.gps_source = source;
  std::unique_ptr<io::ByteStream> stream;
  if (s.transport.kind == Transport::Kind::Tcp) {
    io::TcpConfig t;
    t.host = s.transport.tcp.host;
    t.port = static_cast<uint16_t>(s.transport.tcp.port);
    t.connect_timeout = s.transport.tcp.connect_timeout;
    stream = std::make_unique<io::TcpStream>(t);
    c.char_time = Duration();
  } else {
    const io::SerialConfig sc = serial_of(s.transport.serial);
    c.char_time = io::char_time(sc);
    stream = std::make_unique<io::SerialPort>(sc);
  }
  return std::make_unique<NmeaSensor>(std::move(stream), sink, std::move(c));
}
#endif

#if TROLLEY_HAVE_ADC
std::unique_ptr<drivers::Driver> make_adc(const SensorConfig& s, uint16_t, log::RecordSink& sink, std::string& error) {
  adc::AdcConfig c;
  c.rate_hz = s.rate_hz;
  if (s.kind == "adc-iio") {
    c.backend = adc::AdcConfig::Backend::Iio;
    std::string dev = s.transport.iio_device;
    std::string name = dev;
    if (const auto slash = dev.rfind('/'); slash != std::string::npos) name = dev.substr(slash + 1);
    c.iio.device = dev.find('/') == std::string::npos ? "/dev/" + dev : dev;
    c.iio.sysfs_dir = "/sys/bus/iio/devices/" + name;
    c.iio.channels.clear();
    for (const auto& ch : s.channels) c.iio.channels.push_back(ch.iio_channel);
  } else {
    c.backend = adc::AdcConfig::Backend::Modbus;
    c.modbus = modbus_of(s.transport);
    c.channels.clear();
    for (const auto& ch : s.channels) {
      adc::ModbusChannel m;
      m.name = ch.name;
      m.function_code = static_cast<uint8_t>(ch.function);
      m.address = static_cast<uint16_t>(ch.address);
      m.raw_min = static_cast<int32_t>(ch.raw_min);
      m.raw_max = static_cast<int32_t>(ch.raw_max);
      m.is_signed = ch.raw_min < 0;
      m.volts_min = ch.volts_min;
      m.volts_max = ch.volts_max;
      c.channels.push_back(m);
    }
  }
  if (std::string why = adc::validate(c); !why.empty()) {
    error = why;
    return nullptr;
  }
  return std::make_unique<adc::AdcDriver>(std::move(c), sink);
}
#endif

#if TROLLEY_HAVE_ODOMETER
std::unique_ptr<drivers::Driver> make_odometer(const SensorConfig& s, uint16_t, log::RecordSink& sink,
                                               std::string& error) {
  odometer::OdometerConfig c;
  c.rate_hz = s.rate_hz;
  c.pulses_per_rev = static_cast<uint32_t>(s.pulses_per_rev);
  c.quadrature = static_cast<uint32_t>(s.quadrature);
  if (s.kind == "odometer-modbus") {
    c.backend = odometer::OdometerConfig::Backend::Modbus;
    c.modbus = modbus_of(s.transport);
    c.word_order = s.high_word_first ? odometer::WordOrder::HighFirst : odometer::WordOrder::LowFirst;
  } else if (s.kind == "odometer-counter") {
    c.backend = odometer::OdometerConfig::Backend::Counter;
    c.counter_device = s.transport.counter_device;
    for (size_t i = 0; i < 2 && i < s.transport.counter_ids.size(); ++i) {
      c.count_id[i] = static_cast<uint8_t>(s.transport.counter_ids[i]);
    }
  } else {
    c.backend = odometer::OdometerConfig::Backend::Gpio;
    c.gpio_chip = s.transport.gpio_chip;
    for (size_t i = 0; i < 4 && i < s.transport.gpio_lines.size(); ++i) {
      c.gpio_offsets[i] = static_cast<unsigned>(s.transport.gpio_lines[i]);
    }
  }
  if (std::string why = odometer::validate(c); !why.empty()) {
    error = why;
    return nullptr;
  }
  return std::make_unique<odometer::OdometerDriver>(std::move(c), sink);
}
#endif

const std::map<std::string, Factory>& factories() {
  static const std::map<std::string, Factory> f = [] {
    std::map<std::string, Factory> m;
#if TROLLEY_HAVE_NMEA && TROLLEY_HAVE_IO
    m["nmea-gps"] = make_nmea;
#endif
#if TROLLEY_HAVE_ADC && TROLLEY_HAVE_IO
    m["adc-modbus"] = make_adc;
    m["adc-iio"] = make_adc;
#endif
#if TROLLEY_HAVE_ODOMETER && TROLLEY_HAVE_IO
    m["odometer-modbus"] = make_odometer;
    m["odometer-counter"] = make_odometer;
    m["odometer-gpio"] = make_odometer;
#endif
    return m;
  }();
  return f;
}

}  // namespace

bool driver_available(const std::string& kind) { return factories().count(kind) != 0; }

std::unique_ptr<drivers::Driver> make_driver(const SensorConfig& sensor, uint16_t source, log::RecordSink& sink,
                                             std::string& error) {
  const auto it = factories().find(sensor.kind);
  const std::string who = "sensor " + sensor.name + " (" + sensor.kind + ", line " + std::to_string(sensor.line) + ")";
  if (it == factories().end()) {
    error = who + ": no driver for this kind in this build";
    return nullptr;
  }
  std::string why;
  auto d = it->second(sensor, source, sink, why);
  if (!d) error = who + ": " + why;
  return d;
}

}  // namespace trolley::daq
