#include "tools/trolley-sim/devices/modbus_server.hpp"

#include <arpa/inet.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <sys/eventfd.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace trolley::sim::devices {

ModbusServer::ModbusServer(Config cfg) : cfg_(std::move(cfg)) {}

ModbusServer::~ModbusServer() { stop(); }

bool ModbusServer::start(std::string& error) {
  if (thread_.joinable()) return true;
  ctx_ = modbus_new_tcp(cfg_.host.c_str(), cfg_.port);
  if (ctx_ == nullptr) {
    error = "modbus " + cfg_.host + ":" + std::to_string(cfg_.port) + ": " +
            modbus_strerror(errno);
    return false;
  }
  map_ = modbus_mapping_new_start_address(0, 0, 0, 0, 0,
                                          cfg_.counters ? static_cast<int>(kCounterRegisters) : 0,
                                          0, cfg_.adc ? static_cast<int>(kAdcRegisters) : 0);
  if (map_ == nullptr) {
    error = std::string("modbus_mapping_new: ") + modbus_strerror(errno);
    stop();
    return false;
  }
  // Mid-scale = 0 V until the first ADC frame arrives.
  for (size_t i = 0; cfg_.adc && i < kAdcRegisters; ++i) map_->tab_input_registers[i] = 32768;
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) {
    error = std::string("eventfd: ") + std::strerror(errno);
    stop();
    return false;
  }
  if (!listen_locked(error)) {
    stop();
    return false;
  }
  stopping_ = false;
  thread_ = std::thread([this] { serve(); });
  return true;
}

bool ModbusServer::listen_locked(std::string& error) {
  const int fd = modbus_tcp_listen(ctx_, 16);
  if (fd < 0) {
    error = "modbus listen " + cfg_.host + ":" + std::to_string(cfg_.port) + ": " +
            modbus_strerror(errno);
    return false;
  }
  sockaddr_in addr{};
  socklen_t len = sizeof addr;
  if (::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) port_ = ntohs(addr.sin_port);
  if (cfg_.port == 0 && port_ != 0) {
    // Come back on the same port after a disappearance.
    cfg_.port = port_;
    modbus_free(ctx_);
    ctx_ = modbus_new_tcp(cfg_.host.c_str(), cfg_.port);
  }
  listen_fd_ = fd;
  return true;
}

void ModbusServer::close_listener() {
  if (listen_fd_ >= 0) ::close(listen_fd_);
  listen_fd_ = -1;
  for (const int c : clients_) ::close(c);
  clients_.clear();
}

void ModbusServer::stop() {
  stopping_ = true;
  if (wake_fd_ >= 0) {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
  }
  if (thread_.joinable()) thread_.join();
  close_listener();
  if (wake_fd_ >= 0) ::close(wake_fd_);
  wake_fd_ = -1;
  if (ctx_ != nullptr) {
    modbus_set_socket(ctx_, -1);
    modbus_free(ctx_);
    ctx_ = nullptr;
  }
  if (map_ != nullptr) modbus_mapping_free(map_);
  map_ = nullptr;
}

void ModbusServer::set_adc(const std::array<uint16_t, kAdcRegisters>& counts) {
  if (!cfg_.adc) return;
  std::lock_guard lock(mu_);
  std::copy(counts.begin(), counts.end(), map_->tab_input_registers);
}

void ModbusServer::set_counters(const std::array<uint16_t, kCounterRegisters>& regs) {
  if (!cfg_.counters) return;
  std::lock_guard lock(mu_);
  std::copy(regs.begin(), regs.end(), map_->tab_registers);
}

void ModbusServer::set_timeout(Module m, bool on) {
  std::lock_guard lock(mu_);
  timeout_[m] = on;
}

void ModbusServer::set_exception(Module m, uint8_t code) {
  std::lock_guard lock(mu_);
  exception_[m] = code;
}

void ModbusServer::set_present(Module m, bool present) {
  {
    std::lock_guard lock(mu_);
    present_[m] = present;
  }
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
}

ModbusServer::Stats ModbusServer::stats() const {
  std::lock_guard lock(mu_);
  return stats_;
}

int ModbusServer::module_of_function(int function) const {
  switch (function) {
    case MODBUS_FC_READ_INPUT_REGISTERS: return kAdc;
    case MODBUS_FC_READ_HOLDING_REGISTERS:
    case MODBUS_FC_WRITE_SINGLE_REGISTER:
    case MODBUS_FC_WRITE_MULTIPLE_REGISTERS:
    case MODBUS_FC_WRITE_AND_READ_REGISTERS: return kCounters;
    default: return -1;
  }
}

void ModbusServer::serve() {
  uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
  const int header = modbus_get_header_length(ctx_);
  while (!stopping_) {
    // Presence changes: the listener exists while any module of this server is present.
    bool any_present = false;
    {
      std::lock_guard lock(mu_);
      any_present = (cfg_.adc && present_[kAdc]) || (cfg_.counters && present_[kCounters]);
    }
    if (!any_present && listen_fd_ >= 0) close_listener();
    if (any_present && listen_fd_ < 0) {
      std::string error;
      if (!listen_locked(error)) {
        std::lock_guard lock(mu_);
        ++stats_.receive_errors;  // port taken meanwhile: retry on the next round
      }
    }

    fd_set rd;
    FD_ZERO(&rd);
    int maxfd = wake_fd_;
    FD_SET(wake_fd_, &rd);
    if (listen_fd_ >= 0) {
      FD_SET(listen_fd_, &rd);
      maxfd = std::max(maxfd, listen_fd_);
    }
    for (const int c : clients_) {
      FD_SET(c, &rd);
      maxfd = std::max(maxfd, c);
    }
    timeval tv{0, 200000};
    const int n = ::select(maxfd + 1, &rd, nullptr, nullptr, &tv);
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (FD_ISSET(wake_fd_, &rd)) {
      uint64_t v = 0;
      [[maybe_unused]] const ssize_t r = ::read(wake_fd_, &v, sizeof v);
      continue;  // re-evaluate presence before serving
    }
    if (listen_fd_ >= 0 && FD_ISSET(listen_fd_, &rd)) {
      const int c = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (c >= 0) {
        clients_.push_back(c);
        std::lock_guard lock(mu_);
        ++stats_.connections;
      }
    }
    for (size_t i = 0; i < clients_.size();) {
      const int c = clients_[i];
      if (!FD_ISSET(c, &rd)) {
        ++i;
        continue;
      }
      modbus_set_socket(ctx_, c);
      const int rc = modbus_receive(ctx_, query);
      bool close_it = false;
      if (rc < 0) {
        close_it = true;
        if (errno != ECONNRESET) {
          std::lock_guard lock(mu_);
          ++stats_.receive_errors;
        }
      } else if (rc > 0) {
        const int module = module_of_function(query[header]);
        std::lock_guard lock(mu_);
        ++stats_.requests;
        const bool held = module == kAdc ? cfg_.adc : module == kCounters ? cfg_.counters : false;
        if (module >= 0 && !present_[static_cast<size_t>(module)]) {
          ++stats_.closed_absent;
          close_it = true;
        } else if (module >= 0 && timeout_[static_cast<size_t>(module)]) {
          ++stats_.timeouts_injected;
        } else if (module >= 0 && exception_[static_cast<size_t>(module)] != 0) {
          ++stats_.exceptions_injected;
          if (modbus_reply_exception(ctx_, query, exception_[static_cast<size_t>(module)]) < 0)
            close_it = true;
        } else if (module >= 0 && !held) {
          if (modbus_reply_exception(ctx_, query, MODBUS_EXCEPTION_ILLEGAL_FUNCTION) < 0)
            close_it = true;
        } else {
          ++stats_.replies;
          if (modbus_reply(ctx_, query, rc, map_) < 0) close_it = true;
        }
      }
      if (close_it) {
        ::close(c);
        clients_.erase(clients_.begin() + static_cast<std::ptrdiff_t>(i));
      } else {
        ++i;
      }
    }
    modbus_set_socket(ctx_, -1);
  }
}

}  // namespace trolley::sim::devices
