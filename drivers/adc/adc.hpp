#pragma once
// ADC driver: inclinometers, gauge levers, PT100s, reference and ground, one AdcFrame per scan.
// Register map and scaling: drivers/adc/README.md. Backends: a Modbus analogue input module
// (ADAM-6017 style by default) polled at a fixed rate, or a Linux IIO buffered converter.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "daq/log/sink.hpp"
#include "drivers/driver.hpp"
#include "drivers/io/backoff.hpp"
#include "drivers/io/iio.hpp"
#include "drivers/io/modbus.hpp"
#include "drivers/io/reporter.hpp"

namespace trolley::adc {

/// One channel of a Modbus module. volts = volts_min + (raw − raw_min) × (volts_max − volts_min)
/// / (raw_max − raw_min); the default is the ADAM-6017 ±5 V range: raw 0..65535 → −5..+5 V,
/// i.e. volts = raw × 10/65535 − 5.
struct ModbusChannel {
  std::string name;
  uint8_t function_code = 4;      ///< 4 = input registers (ADAM-6017), 3 = holding registers
  uint16_t address = 0;
  bool is_signed = false;         ///< register is int16 (two's complement) rather than uint16
  int32_t raw_min = 0;
  int32_t raw_max = 65535;
  double volts_min = -5.0;
  double volts_max = 5.0;
  double volts(int32_t raw) const;
};

/// The eight default channels (README.md): incl_cross, incl_long, gauge_left, gauge_right,
/// pt100_box, pt100_ambient, ref_4v8, ground at input registers 0..7.
std::vector<ModbusChannel> default_channels();

/// One Modbus request of a scan: `count` registers of `function_code` from `address`;
/// channel_of[k] = configured channel index for register address + k (−1 = unused gap).
struct ModbusRead {
  uint8_t function_code = 4;
  uint16_t address = 0;
  uint16_t count = 0;
  std::vector<int> channel_of;
};
/// Groups channels into as few requests as possible: same function code and addresses at most
/// `max_gap` registers apart share a request (reading a few unused registers is cheaper than
/// another round trip). At most 125 registers per request (Modbus limit).
std::vector<ModbusRead> plan_reads(const std::vector<ModbusChannel>& channels, uint16_t max_gap = 4);

/// Raw counts of a register: uint16 or int16.
inline int32_t register_counts(uint16_t reg, bool is_signed) {
  return is_signed ? static_cast<int32_t>(static_cast<int16_t>(reg)) : static_cast<int32_t>(reg);
}

struct AdcConfig {
  enum class Backend : uint8_t { Modbus, Iio };
  Backend backend = Backend::Modbus;
  double rate_hz = 50.0;          ///< 5..1000 Hz (Modbus: poll rate; IIO: written to sampling_frequency)
  io::ModbusConfig modbus;
  std::vector<ModbusChannel> channels = default_channels();
  io::IioConfig iio;              ///< iio.channels = IIO channel names in record order
  io::BackoffConfig backoff;
};

/// Empty if usable, else "key: reason" (e.g. "rate_hz: must be 5..1000").
std::string validate(const AdcConfig& config);

/// Runs one backend; every error path → counted DeviceStatus record, then recovery.
class AdcDriver final : public drivers::Driver {
 public:
  AdcDriver(AdcConfig config, log::RecordSink& sink);
  void run(std::stop_token stop) override;
  drivers::DriverStatus status() const override { return reporter_.status(); }
  /// Scans whose poll took longer than the period (the schedule skipped ticks).
  uint64_t overruns() const { return overruns_.load(); }

 private:
  void run_modbus(std::stop_token stop);
  void run_iio(std::stop_token stop);
  void push_frame(HostTime t, Duration scan_duration);

  AdcConfig config_;
  io::DeviceReporter reporter_;
  log::AdcFrame frame_;
  std::vector<std::byte> payload_;
  std::atomic<uint64_t> overruns_{0};
};

}  // namespace trolley::adc
