#pragma once
// The clock model's states (docs/timing.md), one definition for the model (timing/clock_model)
// and the ClockModel record (daq/log/records), whose byte is the enum's value.
#include <cstdint>

namespace trolley::timing {

enum class ClockState : uint8_t { Free = 0, Coarse = 1, Locking = 2, Locked = 3, Holdover = 4 };
/// "FREE", "COARSE", "LOCKING", "LOCKED", "HOLDOVER" ("UNKNOWN" for any other byte).
const char* clock_state_name(ClockState s);

}  // namespace trolley::timing
