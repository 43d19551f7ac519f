#include "drivers/nmea/kind.hpp"

#include "drivers/io/settings.hpp"
#include "drivers/nmea/nmea_driver.hpp"

namespace trolley::nmea {
namespace {

using config::Key;

const Key kTransport = Key::choice("transport", {"serial", "tcp"}).def(std::string("serial")).doc("how the receiver is reached");
const Key kTimeSource = Key::boolean("time_source").def(true).doc(
    "feed this receiver's time messages (ZDA/RMC/GGA/PJK/GGK) to the clock model");

/// The NMEA driver codes against a ByteStream it does not own: this owns both.
class NmeaSensor final : public drivers::Driver {
 public:
  NmeaSensor(std::unique_ptr<io::ByteStream> stream, log::RecordSink& sink, NmeaDriverConfig cfg)
      : stream_(std::move(stream)), driver_(*stream_, sink, std::move(cfg)) {}
  void run(std::stop_token stop) override { driver_.run(stop); }
  drivers::DriverStatus status() const override { return driver_.status(); }

 private:
  std::unique_ptr<io::ByteStream> stream_;
  NmeaDriver driver_;
};

drivers::ParsedSensor parse(config::Table& t) {
  NmeaSettings s;
  size_t transport = 0;
  t.get_choice(kTransport, transport);
  if (transport == 0) s.serial = io::read_serial(t, 115200);
  else s.tcp = io::read_tcp(t);
  drivers::ParsedSensor p;
  t.get(kTimeSource, p.time_source);
  p.settings = std::move(s);
  return p;
}

std::unique_ptr<drivers::Driver> build(const drivers::ParsedSensor& p, const drivers::BuildContext& ctx, std::string&) {
  const auto& s = std::any_cast<const NmeaSettings&>(p.settings);
  NmeaDriverConfig c;
  c.gps_source = ctx.source;
  std::unique_ptr<io::ByteStream> stream;
  if (s.tcp) {
    stream = std::make_unique<io::TcpStream>(*s.tcp);
    c.char_time = Duration();
  } else {
    c.char_time = io::char_time(*s.serial);
    stream = std::make_unique<io::SerialPort>(*s.serial);
  }
  return std::make_unique<NmeaSensor>(std::move(stream), ctx.sink, std::move(c));
}

std::vector<Key> keys() {
  std::vector<Key> v{kTransport};
  for (auto& k : io::serial_keys(115200, "transport = \"serial\"")) v.push_back(k);
  for (auto& k : io::tcp_keys("transport = \"tcp\"")) v.push_back(k);
  v.push_back(kTimeSource);
  return v;
}

}  // namespace

const drivers::SensorKind& nmea_gps_kind() {
  static const drivers::SensorKind k{
      .name = "nmea-gps",
      .family = "nmea",
      .summary = "NMEA 0183 GNSS receiver on a serial line or TCP (raw bytes, time messages, fixes)",
      .keys = keys(),
      .records = {log::RecordType::RawBytes, log::RecordType::TimeMessage, log::RecordType::GpsFix,
                  log::RecordType::DeviceStatus},
      .counters = {drivers::Counter::Records, drivers::Counter::Bytes, drivers::Counter::Errors,
                   drivers::Counter::DecodeErrors, drivers::Counter::Reconnects},
      // Receivers send at least one epoch per second; three missing ones are a problem.
      .stale_after_s = 3.0,
      .example = "[[sensor]]\n"
                 "name = \"gps0\"\n"
                 "kind = \"nmea-gps\"\n"
                 "transport = \"serial\"\n"
                 "device = \"/dev/ttyUSB0\"\n"
                 "baud = 115200\n"
                 "time_source = true\n",
      .parse = parse,
      .build = build,
  };
  return k;
}

}  // namespace trolley::nmea
