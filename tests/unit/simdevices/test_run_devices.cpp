// run_devices(), the whole `trolley-sim devices` mode: it ends by itself at the scenario's end,
// on SIGTERM, and on a stop request, and removes its symlink every time.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include "helpers.hpp"

namespace trolley::sim::devices::test {
namespace {

Scenario short_scenario(double stop_s) {
  std::string error;
  auto sc = load_scenario(source_path("config/scenarios/short-gps.toml"), error);
  EXPECT_TRUE(sc.has_value()) << error;
  if (!sc) return {};
  // Only a standstill of `stop_s` seconds: the scenario ends quickly.
  sc->motion.segments.clear();
  MotionSegment s;
  s.kind = MotionSegment::Stop;
  s.duration_s = stop_s;
  sc->motion.segments.push_back(s);
  return *sc;
}

DevicesOptions options(const TempDir& dir) {
  DevicesOptions o;
  o.gps_link = dir / "gps";
  o.modbus_port = 0;
  o.pps_socket = dir / "pps.sock";
  o.lead = Duration::from_ms(100);
  return o;
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

/// Polls `pred` every 10 ms until it holds or `timeout_s` passed; returns whether it held.
template <class Pred>
bool wait_until(Pred pred, double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!pred()) {
    if (seconds_since(t0) > timeout_s) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

/// Whether the emulated GPS port at `link` delivers a byte within `timeout_s`: the player is
/// playing events, not just set up.
bool gps_sends(const std::filesystem::path& link, double timeout_s) {
  const int fd = ::open(link.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return false;
  pollfd p{fd, POLLIN, 0};
  const bool got = ::poll(&p, 1, static_cast<int>(timeout_s * 1000)) == 1 && (p.revents & POLLIN) != 0;
  ::close(fd);
  return got;
}

TEST(SimDevicesRun, EndsAtTheScenarioEndAndRemovesTheSymlink) {
  const Scenario sc = short_scenario(2.0);
  TempDir dir;
  DevicesOptions o = options(dir);
  std::atomic<bool> link_seen{false};
  o.on_ready = [&](const DeviceSet& d) {
    link_seen = std::filesystem::read_symlink(dir / "gps").string() == d.gps_slave_path();
  };
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = run_devices(sc, 1, o, std::stop_token{});
  const double took = seconds_since(t0);
  EXPECT_EQ(rc, 0);
  EXPECT_TRUE(link_seen);
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::symlink_status(dir / "gps")));
  // 2 s of scenario + 0.1 s lead; the generator may close with a last epoch (< 1.5 s more).
  EXPECT_GE(took, 1.9);
  EXPECT_LT(took, 5.0);
}

TEST(SimDevicesRun, SigtermStopsPromptlyAndCleansUp) {
  const Scenario sc = short_scenario(60.0);
  TempDir dir;
  DevicesOptions o = options(dir);
  std::atomic<bool> ready{false};
  o.on_ready = [&](const DeviceSet&) { ready = true; };
  int rc = -1;
  std::thread t([&] { rc = run_devices(sc, 1, o, std::stop_token{}); });
  EXPECT_TRUE(wait_until([&] { return ready.load(); }, 10.0)) << "devices not up after 10 s";
  EXPECT_TRUE(std::filesystem::is_symlink(dir / "gps"));
  // SIGTERM while events play (the first NMEA bytes arrive 0.1 s lead after start).
  EXPECT_TRUE(gps_sends(dir / "gps", 10.0)) << "no NMEA byte within 10 s";
  const auto t_kill = std::chrono::steady_clock::now();
  ::kill(::getpid(), SIGTERM);  // run_devices has its handler installed while it runs
  t.join();
  EXPECT_LT(seconds_since(t_kill), 0.5);  // the player wakes at least every 50 ms
  EXPECT_EQ(rc, 0);
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::symlink_status(dir / "gps")));
}

TEST(SimDevicesRun, StopRequestStopsAndAPortInUseFailsAtStartUp) {
  const Scenario sc = short_scenario(60.0);
  TempDir dir;
  DevicesOptions o = options(dir);
  std::atomic<uint16_t> port{0};
  o.on_ready = [&](const DeviceSet& d) { port = d.modbus_port(); };
  std::stop_source stop;
  int rc = -1;
  std::thread t([&] { rc = run_devices(sc, 1, o, stop.get_token()); });
  EXPECT_TRUE(wait_until([&] { return port.load() != 0; }, 10.0)) << "devices not up after 10 s";
  {
    // A second instance on the same Modbus port cannot start: exit code 1, nothing left behind.
    TempDir dir2;
    DevicesOptions o2 = options(dir2);
    o2.modbus_port = port;
    EXPECT_EQ(run_devices(sc, 1, o2, std::stop_token{}), 1);
    EXPECT_FALSE(std::filesystem::exists(std::filesystem::symlink_status(dir2 / "gps")));
  }
  stop.request_stop();
  t.join();
  EXPECT_EQ(rc, 0);
}

TEST(SimDevicesRun, ParsesDeviceOptions) {
  DevicesOptions o;
  std::string error;
  const std::vector<std::string> args{"--gps-link", "/tmp/x/gps", "--gps-baud=115200",
                                      "--modbus-port", "1600", "--odometer-port=1601",
                                      "--pps-socket", "/tmp/x/pps", "--lead-ms", "250",
                                      "--verbose"};
  ASSERT_TRUE(parse_devices_args(args, o, error)) << error;
  EXPECT_EQ(o.gps_link, "/tmp/x/gps");
  EXPECT_EQ(o.gps_baud, 115200u);
  EXPECT_EQ(o.modbus_port, 1600);
  EXPECT_EQ(o.odometer_port, 1601);
  EXPECT_EQ(o.pps_socket, "/tmp/x/pps");
  EXPECT_EQ(o.lead, Duration::from_ms(250));
  EXPECT_TRUE(o.verbose);
  const std::vector<std::string> bad{"--modbus-port", "70000"};
  EXPECT_FALSE(parse_devices_args(bad, o, error));
  EXPECT_EQ(error, "--modbus-port: not a port number: 70000");
  const std::vector<std::string> unknown{"--bogus"};
  EXPECT_FALSE(parse_devices_args(unknown, o, error));
  EXPECT_EQ(error, "--bogus: unknown option");
}

}  // namespace
}  // namespace trolley::sim::devices::test
