// The trolley-sim program: subcommands write what they promise; a bad scenario fails with the
// file:line:col: key: reason message and a non-zero exit status.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

std::string sim_binary() {
  const char* b = std::getenv("TROLLEY_BUILD_DIR");
  return b ? std::string(b) + "/tools/trolley-sim/trolley-sim" : "";
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

class SimCli : public ::testing::Test {
 protected:
  void SetUp() override {
    bin_ = sim_binary();
    if (bin_.empty() || !fs::exists(bin_)) GTEST_SKIP() << "trolley-sim not built (TROLLEY_BUILD_DIR unset)";
    dir_ = fs::temp_directory_path() / ("trolley-sim-cli-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  int run(const std::string& args) {
    const std::string cmd = bin_ + " " + args + " >" + (dir_ / "out").string() + " 2>" + (dir_ / "err").string();
    const int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  std::string bin_;
  fs::path dir_;
};

TEST_F(SimCli, TruthCalibrationAndLogCommands) {
  ASSERT_EQ(run("truth config/scenarios/short-gps.toml -o " + (dir_ / "t.csv").string()), 0) << slurp(dir_ / "err");
  const std::string csv = slurp(dir_ / "t.csv");
  EXPECT_EQ(csv.rfind("t_gps_s,chainage_m,E_m,N_m,H_m,azimuth_rad,curvature_per_m,cant_mm,twist_mm_per_m,"
                      "gauge_mm,gradient_mrad,speed_m_s,slew_mm,lift_mm,t_host_s,roll_rad,pitch_rad,yaw_rad",
                      0),
            0u);
  EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 17000);  // ~186 s at 100 Hz
  EXPECT_NE(slurp(dir_ / "t.csv.design.toml").find("type = \"clothoid\""), std::string::npos);

  ASSERT_EQ(run("calibration config/scenarios/short-gps.toml"), 0);
  EXPECT_NE(slurp(dir_ / "out").find("[inclinometer.cross]"), std::string::npos);

  ASSERT_EQ(run("log config/scenarios/short-gps.toml -o " + (dir_ / "run").string()), 0) << slurp(dir_ / "err");
  EXPECT_TRUE(fs::exists(dir_ / "run" / "manifest.json"));
  EXPECT_TRUE(fs::exists(dir_ / "run" / "segment-000000.trl"));
}

TEST_F(SimCli, BadScenarioFailsWithPosition) {
  std::ofstream(dir_ / "bad.toml") << "[track]\nelements = [ { type = \"line\", length_m = 10.0 } ]\n"
                                      "[motion]\nsegments = []\nspeed = 3\n";
  EXPECT_EQ(run("truth " + (dir_ / "bad.toml").string() + " -o " + (dir_ / "x.csv").string()), 1);
  EXPECT_NE(slurp(dir_ / "err").find("bad.toml:5:1: motion.speed: unknown key"), std::string::npos)
      << slurp(dir_ / "err");
  EXPECT_EQ(run("frobnicate config/scenarios/short-gps.toml"), 2);
}

}  // namespace
