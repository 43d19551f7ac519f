#pragma once
// A Modbus TCP server (libmodbus) emulating the ADAM-style modules of drivers/adc/README.md and
// drivers/odometer/README.md on one listening socket. The register tables of the two modules do
// not overlap, so one server can hold both, and both drivers may point at the same host:port:
//
//   table                    function codes       owner (device)
//   input registers 0..7     4                    ADC (ADAM-6017): counts of channels 0..7
//   holding registers 0..7   3, 6, 16, 23         counters (ADAM-6051): 4 x 32 bit, low word first
//
// Requests for addresses outside a table get exception 2 (illegal data address) from
// libmodbus; coils and discrete inputs do not exist (exception 2). Any unit id is answered.
//
// One server thread serves every client (select over the listening socket and all client
// sockets). The player thread updates the register image and the fault state under a mutex.
//
// Faults, per owning device (selected by the request's function code):
//   timeout    requests are read and never answered (the client's response timeout expires)
//   exception  requests are answered with the given exception code (e.g. 4 = server failure)
//   absent     the device has disappeared: a request for its table closes the connection; when
//              every device of the server is absent the listening socket is closed too
//              (connections refused) and re-opened on the same port when one returns.
#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "tools/trolley-sim/devices/registers.hpp"

typedef struct _modbus modbus_t;
typedef struct _modbus_mapping_t modbus_mapping_t;

namespace trolley::sim::devices {

class ModbusServer {
 public:
  /// Which emulated module a request belongs to.
  enum Module : uint8_t { kAdc = 0, kCounters = 1 };
  static constexpr size_t kModules = 2;

  struct Config {
    std::string host = "127.0.0.1";
    uint16_t port = 1502;  ///< 0 = any free port (see port())
    /// Which modules this server holds (a request for a module it does not hold gets
    /// exception 1, illegal function).
    bool adc = true;
    bool counters = true;
  };
  struct Stats {
    uint64_t connections = 0;
    uint64_t requests = 0;
    uint64_t replies = 0;
    uint64_t exceptions_injected = 0;
    uint64_t timeouts_injected = 0;      ///< requests left unanswered on purpose
    uint64_t closed_absent = 0;          ///< connections closed because the device was absent
    uint64_t receive_errors = 0;         ///< malformed requests, resets
  };

  explicit ModbusServer(Config cfg);
  ~ModbusServer();
  ModbusServer(const ModbusServer&) = delete;
  ModbusServer& operator=(const ModbusServer&) = delete;

  /// Listens and starts the server thread. False with `error` (e.g. port in use).
  [[nodiscard]] bool start(std::string& error);
  /// Stops the thread, closes every socket.
  void stop();
  /// The port actually listened on (useful with Config::port = 0).
  uint16_t port() const { return port_; }

  void set_adc(const std::array<uint16_t, kAdcRegisters>& counts);
  void set_counters(const std::array<uint16_t, kCounterRegisters>& regs);

  void set_timeout(Module m, bool on);
  /// code 0 ends the exception window.
  void set_exception(Module m, uint8_t code);
  void set_present(Module m, bool present);

  Stats stats() const;

 private:
  void serve();
  bool listen_locked(std::string& error);
  void close_listener();
  int module_of_function(int function) const;

  Config cfg_;
  uint16_t port_ = 0;
  modbus_t* ctx_ = nullptr;
  modbus_mapping_t* map_ = nullptr;
  int listen_fd_ = -1;
  int wake_fd_ = -1;  ///< eventfd: wakes the server thread on state changes and stop
  std::vector<int> clients_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};

  mutable std::mutex mu_;  // guards map_ contents, the fault state and stats_
  std::array<bool, kModules> timeout_{};
  std::array<uint8_t, kModules> exception_{};
  std::array<bool, kModules> present_{true, true};
  Stats stats_;
};

}  // namespace trolley::sim::devices
