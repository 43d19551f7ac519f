// The daemon's stderr journal: priority prefixes, one line per event, rate-limited repeats.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "daq/core/journal.hpp"

using namespace trolley;
using namespace trolley::daq;

namespace {
std::string read_all(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string s;
  char buf[512];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  return s;
}
}  // namespace

TEST(DaqJournal, PriorityPrefixAndSingleLine) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  Journal j(f);
  j.log(Priority::Error, "disk full");
  j.log(Priority::Info, "two\nlines");
  EXPECT_EQ(read_all(f), "<3>disk full\n<6>two lines\n");
  std::fclose(f);
}

TEST(DaqJournal, RepeatsAreCountedNotPrinted) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  Journal j(f, Duration::from_s(10));
  const HostTime t0 = HostTime::from_ns(1'000'000'000);
  EXPECT_TRUE(j.log_limited("gps.reconnect", Priority::Warning, "gps0: reconnect", t0));
  for (int i = 1; i <= 41; ++i) {
    EXPECT_FALSE(j.log_limited("gps.reconnect", Priority::Warning, "gps0: reconnect", t0 + Duration::from_ms(100 * i)));
  }
  // Another key is independent.
  EXPECT_TRUE(j.log_limited("adc.timeout", Priority::Warning, "adc: timeout", t0));
  EXPECT_TRUE(j.log_limited("gps.reconnect", Priority::Warning, "gps0: reconnect", t0 + Duration::from_s(11)));
  EXPECT_EQ(j.suppressed(), 41u);
  EXPECT_EQ(read_all(f),
            "<4>gps0: reconnect\n<4>adc: timeout\n<4>gps0: reconnect (repeated 41 times)\n");
  std::fclose(f);
}
