#include "drivers/odometer/kind.hpp"

#include "drivers/io/settings.hpp"

namespace trolley::odometer {
namespace {

using config::Key;
namespace unit = config::unit;

const Key kRate = Key::number("rate_hz", unit::hz).range(1, 1000).def(20.0).doc("samples per second");
const Key kPulses = Key::integer("pulses_per_rev").range(1, 1000000).def(int64_t{2000}).doc("encoder lines per revolution");
const Key kQuadrature = Key::integer("quadrature").range(1, 4).def(int64_t{4}).doc("edges counted per line: 1, 2 or 4");
const Key kHighWordFirst =
    Key::boolean("high_word_first").def(false).doc("32-bit counters: high word first (Moxa) instead of low word first (ADAM-6051)");
const Key kCounterDevice = Key::string("device").need().doc("Linux counter chardev holding both wheels' counts, e.g. /dev/counter0");
const Key kCountIds = Key::array("count_ids", config::Type::IntegerArray).items(2, 2).range(0, 255).doc(
    "countN of the left and the right wheel; default [0, 1]");
const Key kChip = Key::string("chip").need().doc("GPIO chip, e.g. gpiochip0");
const Key kLines = Key::array("lines", config::Type::IntegerArray).items(4, 4).range(0, 1023).need().doc(
    "line offsets: left A, left B, right A, right B");

/// The keys every odometer kind shares, after its transport's.
std::vector<Key> with_common(std::vector<Key> v) {
  v.push_back(kRate);
  v.push_back(kPulses);
  v.push_back(kQuadrature);
  return v;
}

void read_common(config::Table& t, OdometerConfig& c) {
  t.get(kRate, c.rate_hz);
  t.get(kPulses, c.pulses_per_rev);
  if (t.get(kQuadrature, c.quadrature) && c.quadrature == 3) t.error("quadrature", "must be 1, 2 or 4");
}

/// An array key of exactly N indices (its declaration fixes the count and range) into `out`.
template <class T, size_t N>
void read_indices(config::Table& t, const Key& k, std::array<T, N>& out) {
  std::vector<int64_t> v;
  if (t.get(k, v))
    for (size_t i = 0; i < N; ++i) out[i] = static_cast<T>(v[i]);
}

drivers::ParsedSensor done(OdometerConfig c) {
  drivers::ParsedSensor p;
  p.settings = std::move(c);
  return p;
}

drivers::ParsedSensor parse_modbus(config::Table& t) {
  OdometerConfig c;
  c.backend = OdometerConfig::Backend::Modbus;
  c.modbus = io::read_modbus(t);
  bool high_first = false;
  t.get(kHighWordFirst, high_first);
  c.word_order = high_first ? WordOrder::HighFirst : WordOrder::LowFirst;
  read_common(t, c);
  return done(std::move(c));
}

drivers::ParsedSensor parse_counter(config::Table& t) {
  OdometerConfig c;
  c.backend = OdometerConfig::Backend::Counter;
  t.get(kCounterDevice, c.counter_device);
  read_indices(t, kCountIds, c.count_id);
  read_common(t, c);
  return done(std::move(c));
}

drivers::ParsedSensor parse_gpio(config::Table& t) {
  OdometerConfig c;
  c.backend = OdometerConfig::Backend::Gpio;
  t.get(kChip, c.gpio_chip);
  read_indices(t, kLines, c.gpio_offsets);
  read_common(t, c);
  return done(std::move(c));
}

const std::vector<log::RecordType> kRecords = {log::RecordType::OdometerSample, log::RecordType::DeviceStatus};
const std::vector<drivers::Counter> kCounters = {drivers::Counter::Records, drivers::Counter::Errors,
                                                 drivers::Counter::Reconnects};
// At the lowest rate (1 Hz) two missing samples are a stall.
constexpr double kStaleAfterS = 2.0;

drivers::SensorKind kind(std::string_view name, std::string_view summary, std::vector<Key> keys,
                         std::string_view example, drivers::ParsedSensor (*parse)(config::Table&)) {
  return drivers::SensorKind{
      .name = name,
      .family = "odometer",
      .summary = summary,
      .keys = with_common(std::move(keys)),
      .records = kRecords,
      .counters = kCounters,
      .stale_after_s = kStaleAfterS,
      .example = example,
      .parse = parse,
      .build = drivers::build_validated<OdometerConfig, OdometerDriver>,
  };
}

}  // namespace

const drivers::SensorKind& odometer_modbus_kind() {
  static const drivers::SensorKind k = kind(
      "odometer-modbus", "wheel encoders on a Modbus counter module (ADAM-6051 style)",
      [] {
        std::vector<Key> v = io::modbus_keys();
        v.push_back(kHighWordFirst);
        return v;
      }(),
      "[[sensor]]\n"
      "name = \"odo\"\n"
      "kind = \"odometer-modbus\"\n"
      "transport = \"tcp\"\n"
      "host = \"192.168.1.21\"\n"
      "port = 502\n"
      "rate_hz = 20\n"
      "pulses_per_rev = 2000\n"
      "quadrature = 4\n"
      "high_word_first = false\n",
      parse_modbus);
  return k;
}

const drivers::SensorKind& odometer_counter_kind() {
  static const drivers::SensorKind k = kind("odometer-counter", "wheel encoders on a Linux counter chardev",
                                            {kCounterDevice, kCountIds},
                                            "[[sensor]]\n"
                                            "name = \"odo\"\n"
                                            "kind = \"odometer-counter\"\n"
                                            "device = \"/dev/counter0\"\n"
                                            "count_ids = [0, 1]\n"
                                            "rate_hz = 20\n",
                                            parse_counter);
  return k;
}

const drivers::SensorKind& odometer_gpio_kind() {
  static const drivers::SensorKind k = kind("odometer-gpio", "wheel encoders in quadrature on GPIO lines, decoded in user space",
                                            {kChip, kLines},
                                            "[[sensor]]\n"
                                            "name = \"odo\"\n"
                                            "kind = \"odometer-gpio\"\n"
                                            "chip = \"gpiochip0\"\n"
                                            "lines = [17, 18, 22, 23]\n"
                                            "rate_hz = 20\n",
                                            parse_gpio);
  return k;
}

}  // namespace trolley::odometer
