#pragma once
// Register images of the emulated Modbus modules, exactly as drivers/adc/README.md and
// drivers/odometer/README.md define them. Pure functions: no I/O, no allocation.
//
//   ADC (ADAM-6017 style): input registers (FC 4), addresses 0..7 = channels 0..7, unsigned
//     16-bit counts, 0x0000 = -5 V, 0xFFFF = +5 V; the count of a voltage is the model's
//     sim::adc_counts() (tools/trolley-sim/model/events.hpp), the same one `log` mode uses.
//   Counters (ADAM-6051 style): holding registers (FC 3), one 32-bit unsigned up-counter per
//     two registers, LOW word first: counter 0 = left forward (0,1), 1 = left backward (2,3),
//     2 = right forward (4,5), 3 = right backward (6,7); each counter wraps at 2^32.
#include <array>
#include <cstddef>
#include <cstdint>

#include "daq/log/records.hpp"

namespace trolley::sim::devices {

inline constexpr size_t kAdcRegisters = 8;      ///< input registers 0..7 (FC 4)
inline constexpr size_t kCounterRegisters = 8;  ///< holding registers 0..7 (FC 3)

/// The ADAM-6051 register image of both wheels' forward/backward counts (wheel [0] = left,
/// [1] = right); counts are taken modulo 2^32, low word first.
std::array<uint16_t, kCounterRegisters> counter_registers(
    const std::array<log::WheelCounts, 2>& wheels);

}  // namespace trolley::sim::devices
