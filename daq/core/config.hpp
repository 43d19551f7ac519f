#pragma once
// trolleyd's configuration (TOML). Every key, its unit and its default are documented in
// config/trolleyd.example.toml; this header mirrors that file. Parsing is strict: an unknown key,
// a value of the wrong type or out of range is an error reported as `file:line: key: reason`
// (all errors at once, one per line), and the daemon does not start.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "timing/time.hpp"

namespace trolley::daq {

/// Byte-stream settings of a serial line (8N1 115200 unless configured).
struct SerialSettings {
  std::string device;            ///< e.g. /dev/ttyUSB0 or a pty symlink of the simulator
  int baud = 115200;             ///< any rate; non-standard ones via termios2
  int data_bits = 8;             ///< 5..8
  char parity = 'N';             ///< 'N', 'E', 'O'
  int stop_bits = 1;             ///< 1 or 2
  bool rs485 = false;            ///< enable kernel RS-485 direction control
};

/// TCP client settings.
struct TcpSettings {
  std::string host;
  int port = 0;                  ///< 1..65535
  Duration connect_timeout = Duration::from_s(2);
};

/// How a device is reached: a byte stream (serial or TCP) or Modbus (TCP or RTU).
struct Transport {
  enum class Kind { Serial, Tcp, ModbusTcp, ModbusRtu, Iio, Counter, Gpio };
  Kind kind = Kind::Serial;
  SerialSettings serial;         ///< Serial, ModbusRtu
  TcpSettings tcp;               ///< Tcp, ModbusTcp
  int unit_id = 1;               ///< Modbus slave/unit id, 0..247
  Duration response_timeout = Duration::from_ms(100);  ///< Modbus reply timeout per request
  int retries = 1;               ///< Modbus retries per poll before it counts as failed
  std::string iio_device;        ///< Iio: sysfs device dir or name, e.g. iio:device0
  std::string counter_device;    ///< Counter: /dev/counterN holding both wheels' counts
  std::vector<int> counter_ids = {0, 1};  ///< Counter: countN of the left and right wheel
  std::string gpio_chip;         ///< Gpio: e.g. gpiochip0
  std::vector<int> gpio_lines;   ///< Gpio: A,B line offsets, left wheel then right wheel
};

/// One ADC channel (Modbus register map; the default is the ADAM-6017-style map of
/// drivers/adc/README.md: FC 4, addresses 0..7, counts 0..65535 <-> -5..+5 V).
struct AdcChannelConfig {
  std::string name;
  int address = 0;               ///< register address (Modbus) or scan index (IIO)
  int function = 4;              ///< Modbus function code 3 (holding) or 4 (input)
  double raw_min = 0, raw_max = 65535;   ///< converter counts at volts_min / volts_max
  double volts_min = -5.0, volts_max = 5.0;
  std::string iio_channel;       ///< IIO: sysfs channel name, e.g. in_voltage0 (default in_voltage<index>)
};

/// One `[[sensor]]` table.
struct SensorConfig {
  std::string name;              ///< unique, [A-Za-z0-9._-]; shown in status and the manifest
  std::string kind;              ///< nmea-gps, adc-modbus, adc-iio, odometer-modbus, odometer-counter, odometer-gpio
  int line = 0;                  ///< line of the table in the file, for later error messages
  bool enabled = true;
  int rt_priority = 0;           ///< SCHED_FIFO priority 1..99 of the driver thread; 0 = normal scheduling
  int cpu = -1;                  ///< CPU the driver thread is pinned to; -1 = any
  Transport transport;
  double rate_hz = 20.0;         ///< sampling rate (ADC, odometer); unused by stream sensors
  // nmea-gps
  bool time_source = true;       ///< feed its time messages to the clock model
  // adc-*
  std::vector<AdcChannelConfig> channels;
  // odometer-*
  int pulses_per_rev = 2000;     ///< encoder lines per revolution
  int quadrature = 4;            ///< edges counted per line (1, 2 or 4)
  bool high_word_first = false;  ///< 32-bit counters: Moxa order (high word first)
  std::string details_json;      ///< the sensor's table as JSON, for the manifest
};

/// `[timing]`: PPS source and the clock model.
struct TimingConfig {
  std::string pps = "none";      ///< none, socket (simulator), kernel (/dev/ppsN), gpio
  std::string pps_path;          ///< socket path, /dev/ppsN, or gpiochip name
  int pps_gpio_line = -1;        ///< gpio: line offset
  bool pps_clear_edge = false;   ///< use the clear edge instead of the assert edge
  Duration pair_min = Duration::from_ms(20);    ///< pulse -> message delay window
  Duration pair_max = Duration::from_ms(900);
  /// Expected GPS-UTC in seconds; -1 = take the built-in table. When set, start-up fails if the
  /// table (timing/utc.hpp) disagrees for today, i.e. when a leap second was announced that
  /// this build does not know: the operator's statement is checked, never silently overridden.
  int leap_seconds = -1;
  /// Consecutive accepted pulses before the clock model reports LOCKED. 4 at 1 Hz locks ~4 s
  /// after the first pulse (the issue asks for LOCKED within 5 s); the model's own default of 10
  /// is for the offline statistics, the live daemon needs to be ready sooner.
  int lock_min_pulses = 4;
  int rt_priority = 0;
  int cpu = -1;
};

/// `[logging]`: rings, segments, durability, disk guard.
struct LoggingConfig {
  std::filesystem::path data_dir = "/var/lib/trolleyd";
  uint64_t ring_bytes = 4u << 20;                    ///< per producer
  Duration fdatasync_interval = Duration::from_ms(100);
  uint64_t segment_max_bytes = 64u << 20;
  Duration segment_max_duration = Duration::from_s(600);
  uint64_t min_free_bytes = 256u << 20;              ///< disk guard threshold
};

/// `[control]`: the control socket.
struct ControlConfig {
  std::filesystem::path socket = "/run/trolleyd/control.sock";
  std::string group;             ///< group owning the socket (mode 0660); empty = the daemon's group
  int max_clients = 8;
};

/// `[daemon]`: process-wide settings.
struct DaemonSettings {
  std::filesystem::path calibration;   ///< calibration.toml snapshotted into every run; empty = none
  bool mlockall = true;                ///< lock memory (needs CAP_IPC_LOCK / LimitMEMLOCK)
  int rt_priority = 0;                 ///< writer thread SCHED_FIFO priority; 0 = normal
  int cpu = -1;                        ///< writer thread CPU; -1 = any
  Duration status_interval = Duration::from_s(1);   ///< sd_notify STATUS and disk-guard period
  bool simulated = false;              ///< mark records kFlagSimulated (sim.toml)
};

struct Config {
  std::filesystem::path file;          ///< where it was read from
  std::string text;                    ///< verbatim content (snapshotted into runs)
  DaemonSettings daemon;
  ControlConfig control;
  LoggingConfig logging;
  TimingConfig timing;
  std::vector<SensorConfig> sensors;
};

/// The sensor kinds this build knows.
const std::vector<std::string>& known_sensor_kinds();

/// Parses configuration text; `file` names it in error messages. On failure returns nullopt and
/// fills `errors` with lines "file:line: key: reason".
std::optional<Config> parse_config(std::string_view text, const std::string& file,
                                   std::vector<std::string>& errors);
/// Reads and parses a file (a missing/unreadable file is an error "file: cannot read: ...").
std::optional<Config> load_config(const std::filesystem::path& file, std::vector<std::string>& errors);

/// Names of runs and sensors: [A-Za-z0-9._-], 1..64 characters, not "." or ".." and not starting
/// with '.', so a name can never leave the data directory or hide there.
bool valid_name(std::string_view name);

}  // namespace trolley::daq
