#pragma once
// The connect-or-back-off step every polling Modbus driver (ADC, odometer) runs at the top of
// its loop: a failed connect is reported (open failure) and retried after the back-off; a new
// connection is reported and restarts the poll schedule at `next_tick`.
#include <stop_token>
#include <string>

#include "drivers/io/backoff.hpp"
#include "drivers/io/modbus.hpp"
#include "drivers/io/reporter.hpp"

namespace trolley::io {

enum class PollReady { Ready, Retry, Stop };

/// Ready: connected, poll now. Retry: not connected, back-off slept, loop again. Stop: stop
/// was requested while waiting.
inline PollReady ensure_connected(ModbusClient& client, DeviceReporter& reporter, Backoff& backoff,
                                  std::stop_token stop, HostTime& next_tick) {
  if (client.is_connected()) return PollReady::Ready;
  std::string error;
  if (!client.connect(error)) {
    reporter.disconnected(error, true);
    return sleep_for(stop, backoff.next()) ? PollReady::Retry : PollReady::Stop;
  }
  reporter.connected(client.describe());
  next_tick = host_now();
  return PollReady::Ready;
}

}  // namespace trolley::io
