#pragma once
// Transport keys shared by the sensor kinds (drivers/<family>/kind.cpp): a serial line, a TCP
// client, a Modbus master. Each is declared once here (config::Key: type, unit, default, range,
// documentation) and read with the same declaration, flat in the [[sensor]] table.
#include <vector>

#include "config/reader/reader.hpp"
#include "drivers/io/modbus.hpp"
#include "drivers/io/serial.hpp"
#include "drivers/io/tcp.hpp"

namespace trolley::io {

/// Serial line keys: device, baud, data_bits, parity, stop_bits, rs485. `default_baud` is the
/// family's usual rate (NMEA receivers 115200, Modbus RTU 9600); `when` says when they apply.
std::vector<config::Key> serial_keys(int64_t default_baud, const std::string& when = "");
SerialConfig read_serial(config::Table& t, int64_t default_baud);

/// TCP client keys: host, port (both required), connect_timeout_ms.
std::vector<config::Key> tcp_keys(const std::string& when = "");
TcpConfig read_tcp(config::Table& t);

/// Modbus keys: transport ("tcp" or "rtu"), the TCP or serial keys of that transport, unit_id,
/// response_timeout_ms, retries.
std::vector<config::Key> modbus_keys();
ModbusConfig read_modbus(config::Table& t);

}  // namespace trolley::io
