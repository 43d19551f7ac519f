// IIO scan_elements parsing and scan decoding; IioBuffer against a fake sysfs tree in a temp
// directory and a FIFO standing in for /dev/iio:deviceN (no IIO hardware here).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>

#include "drivers/io/iio.hpp"
#include "tests/unit/io/test_support.hpp"

using namespace trolley;
using namespace trolley::io;
using trolley::testing::TempDir;

TEST(IioType, ParsesKernelTypeStrings) {
  auto t = parse_iio_type("le:s12/16>>4\n");
  ASSERT_TRUE(t);
  EXPECT_FALSE(t->big_endian);
  EXPECT_TRUE(t->is_signed);
  EXPECT_EQ(t->bits, 12);
  EXPECT_EQ(t->storage_bits, 16);
  EXPECT_EQ(t->shift, 4);
  EXPECT_EQ(t->repeat, 1);
  t = parse_iio_type("be:u24/32>>0");
  ASSERT_TRUE(t);
  EXPECT_TRUE(t->big_endian);
  EXPECT_FALSE(t->is_signed);
  EXPECT_EQ(t->bits, 24);
  t = parse_iio_type("le:s64/64>>0");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->bits, 64);
  t = parse_iio_type("le:u10/16X3>>2");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->repeat, 3);
  EXPECT_EQ(t->storage_bytes(), 6u);
}

TEST(IioType, RejectsMalformed) {
  for (const char* bad : {"", "xe:s12/16>>4", "le:x12/16>>4", "le:s12/12>>0", "le:s12/16>>5", "le:s12/16",
                          "le:s0/16>>0", "le:s12/16>>4junk", "le:s12-16>>4"}) {
    std::string why;
    EXPECT_FALSE(parse_iio_type(bad, &why)) << bad;
    EXPECT_FALSE(why.empty()) << bad;
  }
}

TEST(IioScan, LayoutAlignsEachElementToItsStorage) {
  IioScanLayout l;
  // Inserted out of index order on purpose.
  l.channels.push_back({"in_timestamp", 3, *parse_iio_type("le:s64/64>>0")});
  l.channels.push_back({"in_voltage0", 0, *parse_iio_type("le:u8/8>>0")});
  l.channels.push_back({"in_voltage1", 1, *parse_iio_type("le:s12/16>>4")});
  l.channels.push_back({"in_voltage2", 2, *parse_iio_type("be:u24/32>>0")});
  ASSERT_TRUE(compute_layout(l));
  // u8 at 0, s16 aligned to 2, u32 aligned to 4, s64 aligned to 8; 16 bytes total.
  EXPECT_EQ(l.channels[0].byte_offset, 0u);
  EXPECT_EQ(l.channels[1].byte_offset, 2u);
  EXPECT_EQ(l.channels[2].byte_offset, 4u);
  EXPECT_EQ(l.channels[3].byte_offset, 8u);
  EXPECT_EQ(l.scan_bytes, 16u);
  EXPECT_EQ(l.timestamp_channel, 3);

  IioScanLayout odd;
  odd.channels.push_back({"a", 0, *parse_iio_type("le:u16/16>>0")});
  odd.channels.push_back({"b", 1, *parse_iio_type("le:u8/8>>0")});
  ASSERT_TRUE(compute_layout(odd));
  EXPECT_EQ(odd.scan_bytes, 4u);  // 3 bytes padded to the largest element (2)
  IioScanLayout dup;
  dup.channels.push_back({"a", 0, *parse_iio_type("le:u16/16>>0")});
  dup.channels.push_back({"b", 0, *parse_iio_type("le:u16/16>>0")});
  EXPECT_FALSE(compute_layout(dup));
}

TEST(IioScan, ExtractsSignShiftEndianness) {
  IioChannel c{"x", 0, *parse_iio_type("le:s12/16>>4")};
  // −5 as 12-bit two's complement is 0xFFB; shifted left by 4 → 0xFFB0, little-endian B0 FF.
  const std::byte le[] = {std::byte{0xB0}, std::byte{0xFF}};
  EXPECT_EQ(extract_sample(c, le), -5);
  // +2047 → 0x7FF0, with junk in the 4 low (shifted-out) bits.
  const std::byte le2[] = {std::byte{0xFA}, std::byte{0x7F}};
  EXPECT_EQ(extract_sample(c, le2), 2047);
  IioChannel b{"y", 0, *parse_iio_type("be:u24/32>>0")};
  // Big-endian 0x00 0x12 0x34 0x56 with the top byte unused → 0x123456.
  const std::byte be[] = {std::byte{0xAA}, std::byte{0x12}, std::byte{0x34}, std::byte{0x56}};
  EXPECT_EQ(extract_sample(b, be), 0x123456);
  IioChannel s{"z", 0, *parse_iio_type("be:s16/16>>0")};
  const std::byte be16[] = {std::byte{0x80}, std::byte{0x00}};
  EXPECT_EQ(extract_sample(s, be16), -32768);
  IioChannel ts{"t", 0, *parse_iio_type("le:s64/64>>0")};
  const int64_t v = 1234567890123456789;
  std::byte t8[8];
  std::memcpy(t8, &v, 8);  // host (little-endian) order
  EXPECT_EQ(extract_sample(ts, t8), v);
  IioChannel rep{"r", 0, *parse_iio_type("le:u16/16X2>>0")};
  const std::byte r4[] = {std::byte{1}, std::byte{0}, std::byte{2}, std::byte{1}};
  EXPECT_EQ(extract_sample(rep, r4, 0), 1);
  EXPECT_EQ(extract_sample(rep, r4, 1), 0x0102);
}

namespace {
void put(const std::filesystem::path& p, const std::string& s) { std::ofstream(p) << s << "\n"; }
std::string get(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::string s;
  std::getline(f, s);
  return s;
}
/// A sysfs tree shaped like /sys/bus/iio/devices/iio:device0 of an ADS1015-class converter.
void make_fake_iio(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir / "scan_elements");
  std::filesystem::create_directories(dir / "buffer");
  const auto se = dir / "scan_elements";
  for (int i = 0; i < 4; ++i) {
    const std::string ch = "in_voltage" + std::to_string(i);
    put(se / (ch + "_en"), "0");
    put(se / (ch + "_index"), std::to_string(i));
    put(se / (ch + "_type"), "le:s12/16>>4");
  }
  put(se / "in_timestamp_en", "0");
  put(se / "in_timestamp_index", "4");
  put(se / "in_timestamp_type", "le:s64/64>>0");
  put(dir / "in_voltage_scale", "2.000000");   // shared: 2 mV per LSB
  put(dir / "in_voltage1_scale", "0.500000");  // channel-specific overrides shared
  put(dir / "in_voltage_offset", "0");
  put(dir / "current_timestamp_clock", "realtime");
  put(dir / "buffer" / "enable", "0");
  put(dir / "buffer" / "length", "2");
}
}  // namespace

TEST(IioFakeSysfsAndFifoSeam, ConfiguresBufferAndReadsWholeScans) {
  TempDir tmp;
  const auto sys = tmp.path() / "iio:device0";
  make_fake_iio(sys);
  const auto dev = tmp.path() / "iio_device0";
  ASSERT_EQ(mkfifo(dev.c_str(), 0600), 0);
  IioConfig cfg;
  cfg.device = dev.string();
  cfg.sysfs_dir = sys.string();
  cfg.channels = {"in_voltage0", "in_voltage1"};
  cfg.buffer_length = 32;
  // Writer first so the FIFO has a peer when the reader opens it.
  const int wfd = ::open(dev.c_str(), O_RDWR | O_NONBLOCK);
  ASSERT_GE(wfd, 0);
  IioBuffer b;
  std::string error;
  ASSERT_TRUE(b.open(cfg, error)) << error;
  EXPECT_EQ(get(sys / "scan_elements" / "in_voltage0_en"), "1");
  EXPECT_EQ(get(sys / "scan_elements" / "in_voltage1_en"), "1");
  EXPECT_EQ(get(sys / "scan_elements" / "in_voltage2_en"), "0");
  EXPECT_EQ(get(sys / "scan_elements" / "in_timestamp_en"), "1");
  EXPECT_EQ(get(sys / "current_timestamp_clock"), "monotonic");
  EXPECT_EQ(get(sys / "buffer" / "length"), "32");
  EXPECT_EQ(get(sys / "buffer" / "enable"), "1");
  const IioScanLayout& l = b.layout();
  ASSERT_EQ(l.channels.size(), 3u);
  EXPECT_EQ(l.scan_bytes, 16u);  // s16, s16, pad to 8, s64
  EXPECT_DOUBLE_EQ(l.channels[0].scale, 2.0);
  EXPECT_DOUBLE_EQ(l.channels[1].scale, 0.5);

  // Two and a half scans in the kernel layout, then the rest.
  auto scan = [](int16_t v0, int16_t v1, int64_t ts) {
    std::vector<std::byte> s(16, std::byte{0});
    const uint16_t r0 = static_cast<uint16_t>(static_cast<uint16_t>(v0) << 4);
    const uint16_t r1 = static_cast<uint16_t>(static_cast<uint16_t>(v1) << 4);
    std::memcpy(s.data(), &r0, 2);
    std::memcpy(s.data() + 2, &r1, 2);
    std::memcpy(s.data() + 8, &ts, 8);
    return s;
  };
  std::vector<std::byte> stream;
  for (auto& s : {scan(100, -100, 1000), scan(-2048, 2047, 2000), scan(7, 8, 3000)}) stream.insert(stream.end(), s.begin(), s.end());
  ASSERT_EQ(write(wfd, stream.data(), 40), 40);
  std::vector<std::byte> buf(16 * 8);
  size_t scans = 0;
  HostTime t;
  ASSERT_EQ(b.read(buf, scans, t, Duration::from_ms(500), error), IioBuffer::Status::Scans) << error;
  ASSERT_EQ(scans, 2u);
  EXPECT_EQ(extract_sample(l.channels[0], std::span(buf).subspan(0, 16)), 100);
  EXPECT_EQ(extract_sample(l.channels[1], std::span(buf).subspan(0, 16)), -100);
  EXPECT_EQ(extract_sample(l.channels[0], std::span(buf).subspan(16, 16)), -2048);
  EXPECT_EQ(extract_sample(l.channels[2], std::span(buf).subspan(16, 16)), 2000);
  ASSERT_EQ(write(wfd, stream.data() + 40, 8), 8);
  ASSERT_EQ(b.read(buf, scans, t, Duration::from_ms(500), error), IioBuffer::Status::Scans) << error;
  ASSERT_EQ(scans, 1u);
  EXPECT_EQ(extract_sample(l.channels[1], std::span(buf).subspan(0, 16)), 8);
  EXPECT_EQ(extract_sample(l.channels[2], std::span(buf).subspan(0, 16)), 3000);
  b.close();
  EXPECT_EQ(get(sys / "buffer" / "enable"), "0");
  ::close(wfd);
}

TEST(IioFakeSysfsAndFifoSeam, MissingChannelIsAStartupError) {
  TempDir tmp;
  const auto sys = tmp.path() / "iio:device0";
  make_fake_iio(sys);
  IioConfig cfg;
  cfg.device = (tmp.path() / "nodev").string();
  cfg.sysfs_dir = sys.string();
  cfg.channels = {"in_voltage9"};
  IioBuffer b;
  std::string error;
  EXPECT_FALSE(b.open(cfg, error));
  EXPECT_NE(error.find("in_voltage9"), std::string::npos) << error;
  put(sys / "scan_elements" / "in_voltage0_type", "le:q12/16>>4");
  cfg.channels = {"in_voltage0"};
  EXPECT_FALSE(b.open(cfg, error));
  EXPECT_NE(error.find("in_voltage0_type"), std::string::npos) << error;
}
