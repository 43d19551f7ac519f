// ModbusClient against Debian's pymodbus 3.0 slave (tests/unit/io/modbus_server.py): TCP on
// loopback and RTU over a pty pair; exceptions, timeouts, a vanished server.
#include <gtest/gtest.h>

#include "drivers/io/modbus.hpp"
#include "tests/unit/io/test_support.hpp"

using namespace trolley;
using namespace trolley::io;
using trolley::testing::PyModbusServer;
using trolley::testing::TempDir;

namespace {
ModbusConfig tcp_config(uint16_t port) {
  ModbusConfig c;
  c.transport = ModbusConfig::Transport::Tcp;
  c.host = "127.0.0.1";
  c.port = port;
  c.response_timeout = Duration::from_ms(300);
  c.retries = 1;
  return c;
}
}  // namespace

TEST(ModbusPymodbusTcp, ReadsInputAndHoldingRegisters) {
  TempDir dir;
  PyModbusServer server(dir.path());
  server.control(R"({"input": [0, 1, 32768, 65535, 12345], "holding": [7, 8, 9]})");
  const uint16_t port = server.start_tcp();
  ASSERT_NE(port, 0) << "pymodbus TCP server did not start";
  ModbusClient client(tcp_config(port));
  std::string error;
  ASSERT_TRUE(client.connect(error)) << error;
  uint16_t regs[5] = {};
  ModbusResult r = client.read_registers(4, 0, regs);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(regs[0], 0);
  EXPECT_EQ(regs[2], 32768);
  EXPECT_EQ(regs[3], 65535);
  EXPECT_EQ(regs[4], 12345);
  EXPECT_EQ(r.attempts, 1u);
  EXPECT_LE(r.t_request, r.t_response);
  uint16_t h[2] = {};
  r = client.read_registers(3, 1, h);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(h[0], 8);
  EXPECT_EQ(h[1], 9);
}

TEST(ModbusPymodbusTcp, ExceptionTimeoutWrongUnitAndRecovery) {
  TempDir dir;
  PyModbusServer server(dir.path());
  server.control(R"({"input": [5, 6]})");
  const uint16_t port = server.start_tcp();
  ASSERT_NE(port, 0);
  ModbusConfig cfg = tcp_config(port);
  cfg.retries = 2;
  ModbusClient client(cfg);
  std::string error;
  ASSERT_TRUE(client.connect(error)) << error;
  uint16_t regs[2] = {};

  server.control(R"({"input": [5, 6], "exception": true})");
  ModbusResult r = client.read_registers(4, 0, regs);
  EXPECT_EQ(r.status, ModbusStatus::Exception) << r.error;
  EXPECT_EQ(r.exception_code, 2);   // ILLEGAL DATA ADDRESS, as pymodbus answers a failed validate()
  EXPECT_EQ(r.attempts, 1u);        // an exception is the slave's answer: not retried

  server.control(R"({"input": [5, 6], "stall_s": 0.6})");
  r = client.read_registers(4, 0, regs);
  EXPECT_EQ(r.status, ModbusStatus::Timeout) << r.error;
  EXPECT_EQ(r.attempts, 3u);        // 1 + retries

  server.control(R"({"input": [5, 6]})");
  r = client.read_registers(4, 0, regs);  // first poll after the stall: must be clean at once
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(regs[1], 6);

  // A unit id the slave does not serve: pymodbus ignores it (ignore_missing_slaves) → timeout.
  ModbusConfig other = cfg;
  other.slave = 9;
  other.retries = 0;
  ModbusClient c2(other);
  ASSERT_TRUE(c2.connect(error)) << error;
  r = c2.read_registers(4, 0, regs);
  EXPECT_EQ(r.status, ModbusStatus::Timeout) << r.error;
}

TEST(ModbusPymodbusTcp, ServerGoneIsDisconnectedAndConnectFails) {
  TempDir dir;
  auto server = std::make_unique<PyModbusServer>(dir.path());
  server->control(R"({"input": [1]})");
  const uint16_t port = server->start_tcp();
  ASSERT_NE(port, 0);
  ModbusClient client(tcp_config(port));
  std::string error;
  ASSERT_TRUE(client.connect(error)) << error;
  uint16_t reg[1];
  ASSERT_TRUE(client.read_registers(4, 0, reg).ok());
  server.reset();  // SIGTERM: the socket closes
  ModbusResult r = client.read_registers(4, 0, reg);
  if (r.status == ModbusStatus::Timeout) r = client.read_registers(4, 0, reg);
  EXPECT_EQ(r.status, ModbusStatus::Disconnected) << r.error;
  client.close();
  EXPECT_FALSE(client.connect(error));
  EXPECT_FALSE(error.empty());
}

TEST(ModbusPymodbusRtu, ReadsOverPtyPair) {
  TempDir dir;
  PyModbusServer server(dir.path());
  server.control(R"({"input": [100, 200, 300, 400], "holding": [11, 22]})");
  const std::string dev = server.start_rtu(19200);
  ASSERT_FALSE(dev.empty()) << "pymodbus RTU server did not start";
  ModbusConfig c;
  c.transport = ModbusConfig::Transport::Rtu;
  c.device = dev;
  c.baud = 19200;
  c.response_timeout = Duration::from_ms(500);
  c.retries = 3;  // the first request may be lost while the server opens its end of the pty
  ModbusClient client(c);
  std::string error;
  ASSERT_TRUE(client.connect(error)) << error;
  uint16_t regs[4] = {};
  ModbusResult r = client.read_registers(4, 0, regs);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(regs[0], 100);
  EXPECT_EQ(regs[3], 400);
  uint16_t h[2] = {};
  r = client.read_registers(3, 0, h);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(h[1], 22);
  server.control(R"({"input": [1], "exception": true})");
  r = client.read_registers(4, 0, regs);
  EXPECT_EQ(r.status, ModbusStatus::Exception) << r.error;
  client.close();

  // A slave address nobody answers to on the bus: every attempt times out, counted per attempt.
  server.control(R"({"input": [100, 200, 300, 400]})");
  ModbusConfig other = c;
  other.slave = 9;
  other.retries = 1;
  other.response_timeout = Duration::from_ms(200);
  ModbusClient silent(other);
  ASSERT_TRUE(silent.connect(error)) << error;
  r = silent.read_registers(4, 0, regs);
  EXPECT_EQ(r.status, ModbusStatus::Timeout) << r.error;
  EXPECT_EQ(r.attempts, 2u);
  EXPECT_GE((r.t_response - r.t_request).ns(), 200'000'000 - 5'000'000);  // waited the full timeout (±5 ms slack of select())
  silent.close();
  ModbusClient again(c);
  ASSERT_TRUE(again.connect(error)) << error;
  r = again.read_registers(4, 0, regs);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(regs[2], 300);
}
