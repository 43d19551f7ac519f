#include "drivers/io/settings.hpp"

namespace trolley::io {
namespace {

using config::Key;
namespace unit = config::unit;

const std::vector<std::string> kParity = {"none", "even", "odd"};

struct SerialKeys {
  Key device = Key::string("device").need().doc("serial device, e.g. /dev/ttyUSB0 or a simulator pty");
  Key baud = Key::integer("baud").range(50, 4000000).doc("line rate, any the UART can generate");
  Key data_bits = Key::integer("data_bits").range(5, 8).def(int64_t{8}).doc("data bits per character");
  Key parity = Key::choice("parity", kParity).def(std::string("none")).doc("parity bit");
  Key stop_bits = Key::integer("stop_bits").range(1, 2).def(int64_t{1}).doc("stop bits");
  Key rs485 = Key::boolean("rs485").def(false).doc("kernel RS-485 direction control");
  explicit SerialKeys(int64_t default_baud) { baud.def(default_baud); }
  std::vector<Key> all(const std::string& when) const {
    std::vector<Key> v{device, baud, data_bits, parity, stop_bits, rs485};
    for (auto& k : v) k.when = when;
    return v;
  }
};

const SerialKeys& serial(int64_t default_baud) {
  static const SerialKeys nmea(115200), rtu(9600);
  return default_baud == 9600 ? rtu : nmea;
}

struct TcpKeys {
  Key host = Key::string("host").need().doc("name or address of the device");
  Key port = Key::integer("port").range(1, 65535).need().doc("TCP port");
  Key connect_timeout = Key::number("connect_timeout_ms", unit::ms).range(1, 60000).def(2000.0).doc("connect timeout");
};
const TcpKeys& tcp() {
  static const TcpKeys k;
  return k;
}

struct ModbusKeys {
  Key transport = Key::choice("transport", {"tcp", "rtu"}).def(std::string("tcp")).doc("Modbus TCP or Modbus RTU on a serial line");
  Key unit_id = Key::integer("unit_id").range(0, 247).def(int64_t{1}).doc("Modbus unit id / slave address");
  Key response_timeout =
      Key::number("response_timeout_ms", unit::ms).range(1, 10000).def(100.0).doc("reply timeout per request");
  Key retries = Key::integer("retries").range(0, 10).def(int64_t{1}).doc("retries per poll before it counts as failed");
};
const ModbusKeys& modbus() {
  static const ModbusKeys k;
  return k;
}

Duration duration_of(std::chrono::nanoseconds ns) { return Duration::from_ns(ns.count()); }

}  // namespace

std::vector<config::Key> serial_keys(int64_t default_baud, const std::string& when) {
  return serial(default_baud).all(when);
}

SerialConfig read_serial(config::Table& t, int64_t default_baud) {
  const SerialKeys& k = serial(default_baud);
  SerialConfig c;
  t.get(k.device, c.path);
  t.get(k.baud, c.baud);
  t.get(k.data_bits, c.data_bits);
  t.get(k.parity, c.parity, std::array{Parity::None, Parity::Even, Parity::Odd});
  t.get(k.stop_bits, c.stop_bits);
  t.get(k.rs485, c.rs485.enabled);
  return c;
}

std::vector<config::Key> tcp_keys(const std::string& when) {
  std::vector<Key> v{tcp().host, tcp().port, tcp().connect_timeout};
  for (auto& k : v) k.when = when;
  return v;
}

TcpConfig read_tcp(config::Table& t) {
  TcpConfig c;
  t.get(tcp().host, c.host);
  t.get(tcp().port, c.port);
  std::chrono::nanoseconds ns{c.connect_timeout.ns()};
  t.get(tcp().connect_timeout, ns);
  c.connect_timeout = duration_of(ns);
  return c;
}

std::vector<config::Key> modbus_keys() {
  std::vector<Key> v{modbus().transport};
  for (auto& k : tcp_keys("transport = \"tcp\"")) v.push_back(k);
  for (auto& k : serial_keys(9600, "transport = \"rtu\"")) v.push_back(k);
  v.push_back(modbus().unit_id);
  v.push_back(modbus().response_timeout);
  v.push_back(modbus().retries);
  return v;
}

ModbusConfig read_modbus(config::Table& t) {
  ModbusConfig m;
  size_t mode = 0;
  t.get_choice(modbus().transport, mode);
  if (mode == 0) {
    const TcpConfig c = read_tcp(t);
    m.transport = ModbusConfig::Transport::Tcp;
    m.host = c.host;
    m.port = c.port;
  } else {
    const SerialConfig s = read_serial(t, 9600);
    m.transport = ModbusConfig::Transport::Rtu;
    m.device = s.path;
    m.baud = s.baud;
    m.parity = s.parity == Parity::Even ? 'E' : s.parity == Parity::Odd ? 'O' : 'N';
    m.data_bits = s.data_bits;
    m.stop_bits = s.stop_bits;
    m.rs485 = s.rs485.enabled;
  }
  t.get(modbus().unit_id, m.slave);
  std::chrono::nanoseconds ns{m.response_timeout.ns()};
  t.get(modbus().response_timeout, ns);
  m.response_timeout = duration_of(ns);
  t.get(modbus().retries, m.retries);
  return m;
}

}  // namespace trolley::io
