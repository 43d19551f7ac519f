#include "tools/trolley-sim/devices/registers.hpp"

namespace trolley::sim::devices {

std::array<uint16_t, kCounterRegisters> counter_registers(
    const std::array<log::WheelCounts, 2>& wheels) {
  std::array<uint16_t, kCounterRegisters> regs{};
  const uint64_t counters[4] = {wheels[0].forward, wheels[0].backward, wheels[1].forward,
                                wheels[1].backward};
  for (size_t i = 0; i < 4; ++i) {
    const uint32_t v = static_cast<uint32_t>(counters[i] & 0xFFFFFFFFu);  // wraps at 2^32
    regs[2 * i] = static_cast<uint16_t>(v & 0xFFFFu);                     // low word first
    regs[2 * i + 1] = static_cast<uint16_t>(v >> 16);
  }
  return regs;
}

}  // namespace trolley::sim::devices
