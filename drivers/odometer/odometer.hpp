#pragma once
// Odometer driver: both wheels, forward and backward counts each (log::WheelCounts), unwrapped,
// relative to the first reading after start. Register map: drivers/odometer/README.md.
// Backends: Modbus counter module (ADAM-6051 style), Linux counter chardev, GPIO quadrature.
#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "daq/log/sink.hpp"
#include "drivers/driver.hpp"
#include "drivers/io/backoff.hpp"
#include "drivers/io/counter.hpp"
#include "drivers/io/gpio.hpp"
#include "drivers/io/modbus.hpp"
#include "drivers/io/quadrature.hpp"
#include "drivers/io/reporter.hpp"

namespace trolley::odometer {

/// Unwraps a hardware up-counter of `bits` width (32 for ADAM-6051/Moxa): each reading adds
/// (value − previous) mod 2^bits to a 64-bit total. A step of 2^(bits−1) or more cannot be
/// real counting between two polls (2^31 counts at 8000 counts/rev ≈ 268 000 rev) and means the
/// counter was reset (module power cycle): update() then returns false, re-bases on the new
/// value and leaves the total unchanged.
class UpCounterUnwrap {
 public:
  UpCounterUnwrap() = default;
  explicit UpCounterUnwrap(unsigned bits) : bits_(bits) {}
  /// First call sets the base (total stays 0). Returns false on an implausible step.
  bool update(uint64_t value);
  uint64_t total() const { return total_; }
  bool started() const { return started_; }

 private:
  unsigned bits_ = 32;
  bool started_ = false;
  uint64_t last_ = 0;
  uint64_t total_ = 0;
};

/// Splits a signed position counter (quadrature count of a counter chardev, `bits` wide,
/// wrapping) into forward and backward totals: a change d = (value − previous) interpreted as a
/// signed `bits`-bit number adds d to forward if positive, −d to backward if negative.
class PositionSplitter {
 public:
  PositionSplitter() = default;
  explicit PositionSplitter(unsigned bits) : bits_(bits) {}
  void update(uint64_t value);
  log::WheelCounts counts() const { return counts_; }
  bool started() const { return started_; }

 private:
  unsigned bits_ = 32;
  bool started_ = false;
  uint64_t last_ = 0;
  log::WheelCounts counts_;
};

enum class WordOrder : uint8_t {
  LowFirst,   ///< ADAM-6051: value = reg[a] + 65536 × reg[a+1]
  HighFirst,  ///< Moxa ioLogik: value = 65536 × reg[a] + reg[a+1]
};
/// 32-bit value of two registers in the given word order.
inline uint32_t combine_words(uint16_t first, uint16_t second, WordOrder order) {
  return order == WordOrder::LowFirst ? (static_cast<uint32_t>(second) << 16) | first
                                      : (static_cast<uint32_t>(first) << 16) | second;
}

struct OdometerConfig {
  enum class Backend : uint8_t { Modbus, Counter, Gpio };
  Backend backend = Backend::Modbus;
  double rate_hz = 20.0;                 ///< samples per second, 1..1000
  uint32_t pulses_per_rev = 2000;        ///< encoder lines (metadata for processing)
  uint32_t quadrature = 4;               ///< counts per line (×4 quadrature decoding)
  io::BackoffConfig backoff;

  // Modbus counter module (ADAM-6051 style default map, README.md)
  io::ModbusConfig modbus;
  uint8_t function_code = 3;             ///< holding registers
  uint16_t base_address = 0;             ///< counter k occupies base + 2k, base + 2k + 1
  WordOrder word_order = WordOrder::LowFirst;
  /// Counter index per wheel and direction: {left fwd, left bwd, right fwd, right bwd}.
  std::array<uint8_t, 4> counter_index{0, 1, 2, 3};

  // Linux counter chardev
  std::string counter_device = "/dev/counter0";
  std::array<uint8_t, 2> count_id{0, 1};  ///< countN of the left and right wheel
  uint8_t counter_event = io::counter_abi::kEventChangeOfState;
  unsigned counter_bits = 32;             ///< width of the count register (wrap)

  // GPIO quadrature (libgpiod 1.6)
  std::string gpio_chip = "gpiochip0";
  std::array<unsigned, 4> gpio_offsets{0, 1, 2, 3};  ///< left A, left B, right A, right B

  /// Per wheel: swap forward/backward (encoder mounted mirrored on the right side).
  std::array<bool, 2> invert{false, false};
};

/// Empty if usable, else "key: reason".
std::string validate(const OdometerConfig& config);

class OdometerDriver final : public drivers::Driver {
 public:
  OdometerDriver(OdometerConfig config, log::RecordSink& sink);
  void run(std::stop_token stop) override;
  drivers::DriverStatus status() const override { return reporter_.status(); }

  /// Test seams: run the counter / GPIO backend on already-open fds (pipes carrying
  /// struct counter_event resp. struct gpioevent_data) instead of opening devices.
  void run_counter_fd(std::stop_token stop, int fd);
  void run_gpio_fds(std::stop_token stop, std::array<int, 4> fds, std::array<bool, 4> initial_levels);

 private:
  void run_modbus(std::stop_token stop);
  void counter_loop(std::stop_token stop, io::CounterDevice& dev);
  void gpio_loop(std::stop_token stop, io::GpioLines& lines, const std::array<bool, 4>& levels);
  void push_sample(HostTime t, const log::WheelCounts& left, const log::WheelCounts& right);

  OdometerConfig config_;
  io::DeviceReporter reporter_;
  log::OdometerSample sample_;
  std::vector<std::byte> payload_;
};

}  // namespace trolley::odometer
