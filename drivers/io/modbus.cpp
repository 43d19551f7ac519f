#include "drivers/io/modbus.hpp"

#include <modbus/modbus.h>

#include <unistd.h>

#include <cerrno>

namespace trolley::io {

const char* modbus_status_name(ModbusStatus s) {
  switch (s) {
    case ModbusStatus::Ok: return "ok";
    case ModbusStatus::Timeout: return "timeout";
    case ModbusStatus::Exception: return "exception";
    case ModbusStatus::Protocol: return "protocol";
    case ModbusStatus::Disconnected: return "disconnected";
  }
  return "unknown";
}

ModbusClient::ModbusClient(ModbusConfig config) : config_(std::move(config)) {}

ModbusClient::~ModbusClient() { close(); }

namespace {
void split(Duration d, uint32_t& sec, uint32_t& usec) {
  const int64_t us = d.ns() / 1000;
  sec = static_cast<uint32_t>(us / 1000000);
  usec = static_cast<uint32_t>(us % 1000000);
}
}  // namespace

bool ModbusClient::connect(std::string& error) {
  close();
  modbus_t* ctx = nullptr;
  if (config_.transport == ModbusConfig::Transport::Tcp) {
    const std::string port = std::to_string(config_.port);
    ctx = modbus_new_tcp_pi(config_.host.c_str(), port.c_str());
  } else {
    ctx = modbus_new_rtu(config_.device.c_str(), static_cast<int>(config_.baud), config_.parity,
                         config_.data_bits, config_.stop_bits);
  }
  if (ctx == nullptr) {
    error = std::string("modbus_new: ") + modbus_strerror(errno);
    return false;
  }
  if (modbus_set_slave(ctx, config_.slave) != 0) {
    error = "slave " + std::to_string(config_.slave) + ": " + modbus_strerror(errno);
    modbus_free(ctx);
    return false;
  }
  uint32_t s = 0, us = 0;
  split(config_.response_timeout, s, us);
  modbus_set_response_timeout(ctx, s, us);
  split(config_.byte_timeout, s, us);
  modbus_set_byte_timeout(ctx, s, us);
  // We do our own recovery (flush + retry, reconnect with back-off): libmodbus must not sleep.
  modbus_set_error_recovery(ctx, MODBUS_ERROR_RECOVERY_NONE);
  if (modbus_connect(ctx) != 0) {
    error = "connect " + describe() + ": " + modbus_strerror(errno);
    modbus_free(ctx);
    return false;
  }
  if (config_.transport == ModbusConfig::Transport::Rtu && config_.rs485 &&
      modbus_rtu_set_serial_mode(ctx, MODBUS_RTU_RS485) != 0) {
    error = std::string("rs485: ") + modbus_strerror(errno);
    modbus_close(ctx);
    modbus_free(ctx);
    return false;
  }
  ctx_ = ctx;
  return true;
}

void ModbusClient::close() {
  if (ctx_ == nullptr) return;
  modbus_close(ctx_);
  modbus_free(ctx_);
  ctx_ = nullptr;
}

ModbusResult ModbusClient::read_registers(uint8_t function_code, uint16_t address, std::span<uint16_t> out) {
  ModbusResult r;
  if (ctx_ == nullptr) {
    r.status = ModbusStatus::Disconnected;
    r.error = "not connected";
    return r;
  }
  if ((function_code != 3 && function_code != 4) || out.empty() || out.size() > MODBUS_MAX_READ_REGISTERS) {
    r.status = ModbusStatus::Protocol;
    r.error = "bad request: fc " + std::to_string(function_code) + " count " + std::to_string(out.size());
    return r;
  }
  const int count = static_cast<int>(out.size());
  for (uint32_t attempt = 0; attempt <= config_.retries; ++attempt) {
    ++r.attempts;
    r.t_request = host_now();
    const int n = function_code == 3 ? modbus_read_registers(ctx_, address, count, out.data())
                                     : modbus_read_input_registers(ctx_, address, count, out.data());
    r.t_response = host_now();
    if (n == count) {
      r.status = ModbusStatus::Ok;
      r.error.clear();
      return r;
    }
    const int err = n < 0 ? errno : EMBBADDATA;
    r.error = std::string("fc") + std::to_string(function_code) + " @" + std::to_string(address) + "+" +
              std::to_string(count) + ": " + modbus_strerror(err);
    if (err >= EMBXILFUN && err <= EMBXGTAR) {
      r.status = ModbusStatus::Exception;
      r.exception_code = err - MODBUS_ENOBASE;
      return r;  // the slave's definite answer: no retry
    }
    if (err == ETIMEDOUT) {
      r.status = ModbusStatus::Timeout;
    } else if (err == EMBBADCRC || err == EMBBADDATA || err == EMBBADEXC || err == EMBMDATA ||
               err == EMBBADSLAVE || err == EMBUNKEXC) {
      r.status = ModbusStatus::Protocol;
    } else {
      r.status = ModbusStatus::Disconnected;  // ECONNRESET, EPIPE, EBADF, EIO, ...
      return r;
    }
    // A late answer to this request must not be taken for the answer to the next one. Over TCP
    // a flush cannot catch answers still in flight (they then fail the transaction-id check of
    // every later request), so the connection is renewed; over RTU the line is left to go quiet
    // for one byte timeout and the input is flushed.
    if (config_.transport == ModbusConfig::Transport::Tcp) {
      modbus_close(ctx_);
      if (modbus_connect(ctx_) != 0) {
        r.status = ModbusStatus::Disconnected;
        r.error += std::string("; reconnect: ") + modbus_strerror(errno);
        return r;
      }
    } else {
      const int64_t us = config_.byte_timeout.ns() / 1000;
      if (us > 0) ::usleep(static_cast<useconds_t>(us));
      modbus_flush(ctx_);
    }
  }
  return r;
}

std::string ModbusClient::describe() const {
  const std::string unit = " unit " + std::to_string(config_.slave);
  if (config_.transport == ModbusConfig::Transport::Tcp)
    return "modbus-tcp://" + config_.host + ":" + std::to_string(config_.port) + unit;
  return "modbus-rtu://" + config_.device + " " + std::to_string(config_.baud) + " " +
         std::to_string(config_.data_bits) + config_.parity + std::to_string(config_.stop_bits) + unit;
}

}  // namespace trolley::io
