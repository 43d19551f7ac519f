#pragma once
// Modbus master (client) over TCP or RTU through libmodbus: slave id, response timeout, retries.
// A failed poll is a result, never an exception: the caller counts it, reports it as a
// DeviceStatus record and carries on (reconnecting after a Disconnected result).
#include <cstdint>
#include <span>
#include <string>

#include "timing/time.hpp"

struct _modbus;  // libmodbus context (modbus_t)

namespace trolley::io {

struct ModbusConfig {
  enum class Transport : uint8_t { Tcp, Rtu };
  Transport transport = Transport::Tcp;
  // TCP
  std::string host = "127.0.0.1";
  uint16_t port = 502;
  // RTU
  std::string device;             ///< serial device, e.g. /dev/ttyUSB1
  uint32_t baud = 19200;          ///< libmodbus maps it to a standard termios rate
  char parity = 'N';              ///< 'N', 'E' or 'O'
  uint8_t data_bits = 8;
  uint8_t stop_bits = 1;
  bool rs485 = false;             ///< MODBUS_RTU_RS485 serial mode (kernel RS-485 direction control)
  // both
  int slave = 1;                  ///< unit id (TCP) / slave address (RTU), 1..247 (TCP: 0..255)
  Duration response_timeout = Duration::from_ms(200);  ///< ADAM modules answer in < 50 ms
  Duration byte_timeout = Duration::from_ms(50);       ///< gap allowed inside a response
  uint32_t retries = 1;           ///< extra attempts after a timeout / garbled answer (not after
                                  ///< an exception response, which is the device's real answer)
};

enum class ModbusStatus : uint8_t {
  Ok,
  Timeout,       ///< no (complete) answer within the response timeout, after all retries
  Exception,     ///< the slave answered with an exception (illegal address, busy, ...)
  Protocol,      ///< garbled answer: bad CRC, wrong slave, wrong length
  Disconnected,  ///< connection lost / not connected: close and reconnect with back-off
};
const char* modbus_status_name(ModbusStatus s);

struct ModbusResult {
  ModbusStatus status = ModbusStatus::Ok;
  int exception_code = 0;         ///< Modbus exception code (1..11) for Status::Exception
  uint32_t attempts = 0;          ///< requests sent for this read
  HostTime t_request;             ///< CLOCK_MONOTONIC just before the (last) request was sent
  HostTime t_response;            ///< CLOCK_MONOTONIC just after its answer was complete
  std::string error;              ///< reason text for anything but Ok
  bool ok() const { return status == ModbusStatus::Ok; }
};

/// One libmodbus context. Not thread-safe; owned by one driver thread.
class ModbusClient {
 public:
  explicit ModbusClient(ModbusConfig config);
  ~ModbusClient();
  ModbusClient(const ModbusClient&) = delete;
  ModbusClient& operator=(const ModbusClient&) = delete;

  /// Creates the context and connects. False with `error` on failure; never throws.
  bool connect(std::string& error);
  void close();
  bool is_connected() const { return ctx_ != nullptr; }

  /// Reads `out.size()` registers starting at `address` with function code 3 (holding) or 4
  /// (input). Retries timeouts and garbled answers `retries` times. After any timeout or
  /// garbled answer the TCP connection is renewed (stale answers in flight would otherwise
  /// fail later requests' transaction-id check); RTU waits one byte timeout and flushes.
  ModbusResult read_registers(uint8_t function_code, uint16_t address, std::span<uint16_t> out);

  std::string describe() const;
  const ModbusConfig& config() const { return config_; }

 private:
  ModbusConfig config_;
  ::_modbus* ctx_ = nullptr;
};

}  // namespace trolley::io
