// NMEA framing: partial sentences, garbage, length limit, checksum variants, robustness to how
// the stream is split into reads. Expected checksums are computed here by the definition (XOR of
// the characters between '$' and '*'), independently of the framer.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "drivers/nmea/framer.hpp"
#include "tests/unit/nmea/nmea_test_util.hpp"

using namespace trolley::nmea;
using trolley::nmea::test::FramedCopy;
using trolley::nmea::test::frame_all;
using trolley::nmea::test::read_file;

namespace {

/// "$" + body + "*hh" with the checksum computed by definition.
std::string with_checksum(const std::string& body, bool lower = false) {
  unsigned x = 0;
  for (char c : body) x ^= static_cast<unsigned char>(c);
  char hex[4];
  std::snprintf(hex, sizeof hex, lower ? "%02x" : "%02X", x);
  return "$" + body + "*" + hex;
}

const std::string kGga = "$GPGGA,132820.60,4134.49821229,N,09345.03351845,W,2,09,1.0,278.020,M,-31.442,M,7.6,0133*7E";

std::string all_external_bytes() {
  std::string s;
  for (const char* f : {"gpsd/isync.log", "gpsd/nmea-fuzzy-cases.log", "gpsd/nmea-rtk.log", "gpsd/polarx2.log",
                        "gpsd/skytraq-dgps.log", "gpsd/ublox-zed-f9p-nmea.log", "trimble/trimble_nmea.log"})
    s += read_file(std::string("tests/data/external/") + f);
  return s;
}

}  // namespace

TEST(NmeaFramer, AcceptsAGgaFromGpsdWithUpperAndLowerCaseChecksum) {
  auto f = frame_all(kGga + "\r\n");
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].status, FrameStatus::Ok);
  EXPECT_EQ(f[0].text, kGga);
  std::string lower = kGga;
  lower.back() = 'e';  // *7e
  f = frame_all(lower + "\n");
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].status, FrameStatus::Ok);
}

TEST(NmeaFramer, ChecksumComputedByDefinitionMatches) {
  const std::string s = with_checksum("GNZDA,201530.00,04,07,2002,00,00", true);
  const auto f = frame_all(s + "\r\n");
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].status, FrameStatus::Ok) << s;
}

TEST(NmeaFramer, WrongChecksumIsRejected) {
  std::string s = kGga;
  s[s.size() - 1] = 'F';
  const auto f = frame_all(s + "\r\n");
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].status, FrameStatus::BadChecksum);
}

TEST(NmeaFramer, MalformedChecksumFieldIsRejected) {
  for (const std::string tail : {"*7", "*7EE", "*G1", "*"}) {
    const auto f = frame_all(kGga.substr(0, kGga.size() - 3) + tail + "\r\n");
    ASSERT_EQ(f.size(), 1u) << tail;
    EXPECT_EQ(f[0].status, FrameStatus::BadChecksumField) << tail;
  }
}

TEST(NmeaFramer, SentenceWithoutChecksumIsFlaggedNotTrusted) {
  const std::string s = kGga.substr(0, kGga.size() - 3);
  Framer fr;
  int frames = 0;
  for (char c : s + "\r\n") {
    if (fr.push(c)) {
      ++frames;
      EXPECT_EQ(fr.frame().status, FrameStatus::NoChecksum);
      EXPECT_FALSE(fr.frame().trusted());
      EXPECT_EQ(fr.frame().text, s);
    }
  }
  EXPECT_EQ(frames, 1);
  EXPECT_EQ(fr.counters().no_checksum, 1u);
  EXPECT_EQ(fr.counters().errors(), 1u);
}

TEST(NmeaFramer, GarbageBetweenSentencesIsCountedAndSkipped) {
  const std::string garbage = "xx\x01\xff junk 12*34";  // no start character inside
  const std::string stream = garbage + kGga + "\r\n" + garbage + kGga + "\n";
  Framer fr;
  int ok = 0;
  for (char c : stream)
    if (fr.push(c) && fr.frame().status == FrameStatus::Ok) ++ok;
  EXPECT_EQ(ok, 2);
  EXPECT_EQ(fr.counters().garbage_bytes, 2 * garbage.size());
  EXPECT_EQ(fr.counters().bytes, stream.size());
}

TEST(NmeaFramer, LengthLimitIs130CharactersFromStartToChecksum) {
  // Body length chosen so that '$' + body + "*hh" is exactly 130, then 131 characters.
  const std::string head = "PTNL,XYZ,";
  const std::string ok130 = with_checksum(head + std::string(130 - 4 - head.size(), '1'));
  const std::string long131 = with_checksum(head + std::string(131 - 4 - head.size(), '1'));
  ASSERT_EQ(ok130.size(), 130u);
  ASSERT_EQ(long131.size(), 131u);
  Framer fr;
  std::vector<FramedCopy> got;
  for (char c : long131 + "\r\n" + ok130 + "\r\n")
    if (fr.push(c)) got.push_back({std::string(fr.frame().text), fr.frame().status, fr.frame().offset});
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].status, FrameStatus::TooLong);
  EXPECT_EQ(got[0].text.size(), kMaxSentenceChars);
  EXPECT_EQ(got[1].status, FrameStatus::Ok);
  EXPECT_EQ(got[1].text, ok130);
  EXPECT_EQ(got[1].offset, long131.size() + 2);
  EXPECT_EQ(fr.counters().too_long, 1u);
  EXPECT_EQ(fr.counters().garbage_bytes, 0u);  // the discarded tail belongs to the rejected frame
}

TEST(NmeaFramer, AnEndlessLineWithoutTerminatorNeverOverflows) {
  Framer fr;
  std::string s = "$GPGSV," + std::string(100000, '9');
  int too_long = 0;
  for (char c : s)
    if (fr.push(c)) too_long += fr.frame().status == FrameStatus::TooLong;
  EXPECT_EQ(too_long, 1);
}

TEST(NmeaFramer, StartCharacterInsideASentenceTruncatesItAndStartsANewOne) {
  const std::string stream = "$GPGSV,4,1,15,02" + kGga + "\r\n";
  const auto f = frame_all(stream);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].status, FrameStatus::Truncated);
  EXPECT_EQ(f[0].text, "$GPGSV,4,1,15,02");
  EXPECT_EQ(f[1].status, FrameStatus::Ok);
  EXPECT_EQ(f[1].offset, 16u);
}

TEST(NmeaFramer, CompleteChecksumFollowedDirectlyByNextSentenceIsAccepted) {
  const auto f = frame_all(kGga + kGga + "\r\n");
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].status, FrameStatus::Ok);
  EXPECT_EQ(f[1].status, FrameStatus::Ok);
  EXPECT_EQ(f[1].offset, kGga.size());
}

TEST(NmeaFramer, ControlCharacterInsideASentenceRejectsIt) {
  std::string s = kGga;
  s[20] = '\0';
  const auto f = frame_all(s + "\r\n" + kGga + "\r\n");
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].status, FrameStatus::BadCharacter);
  EXPECT_EQ(f[1].status, FrameStatus::Ok);
}

TEST(NmeaFramer, FinishReportsTheLastSentenceWithoutLineEnd) {
  auto f = frame_all(kGga);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].status, FrameStatus::Ok);
  f = frame_all(kGga.substr(0, 40));
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].status, FrameStatus::Truncated);
}

TEST(NmeaFramer, ResetDropsAPartialSentenceSilently) {
  Framer fr;
  for (char c : kGga.substr(0, 30)) EXPECT_FALSE(fr.push(c));
  EXPECT_TRUE(fr.in_sentence());
  fr.reset();
  EXPECT_FALSE(fr.in_sentence());
  int ok = 0;
  for (char c : kGga + "\r\n")
    if (fr.push(c)) ok += fr.frame().status == FrameStatus::Ok;
  EXPECT_EQ(ok, 1);
  EXPECT_EQ(fr.counters().frames, 1u);
}

TEST(NmeaFramer, ByteByByteEqualsWholeBufferOnAllExternalSamples) {
  const std::string data = all_external_bytes();
  ASSERT_GT(data.size(), 100000u);
  const auto one = frame_all(data, {1});
  const auto whole = frame_all(data, {data.size()});
  EXPECT_GT(one.size(), 2000u);
  EXPECT_EQ(one, whole);
}

TEST(NmeaFramer, RandomSplitsGiveTheSameFrames) {
  const std::string data = all_external_bytes();
  const auto reference = frame_all(data, {data.size()});
  std::mt19937 rng(12345);
  std::uniform_int_distribution<size_t> len(1, 300);
  for (int round = 0; round < 5; ++round) {
    std::vector<size_t> chunks(97);
    for (auto& c : chunks) c = len(rng);
    EXPECT_EQ(frame_all(data, chunks), reference) << "round " << round;
  }
}

TEST(NmeaFramer, RandomGarbageNeverProducesATrustedFrameByAccidentOfLength) {
  // Random printable bytes with no '$': nothing is framed at all; every byte is garbage.
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> ch(0x25, 0x7e);  // excludes '$' (0x24) and '!' (0x21)
  std::string junk(50000, ' ');
  for (auto& c : junk) c = static_cast<char>(ch(rng));
  Framer fr;
  for (char c : junk) EXPECT_FALSE(fr.push(c));
  EXPECT_EQ(fr.counters().garbage_bytes, junk.size());
}

TEST(NmeaFramer, InterleavedGarbageAroundRealSentencesKeepsEveryRealSentence) {
  // Real sentences with random garbage (no start/terminator bytes) after each line end.
  const std::string data = read_file("tests/data/external/gpsd/nmea-rtk.log");
  std::mt19937 rng(99);
  std::uniform_int_distribution<int> ch(0x80, 0xff);
  std::uniform_int_distribution<int> n(0, 12);
  std::string noisy;
  for (char c : data) {
    noisy += c;
    if (c == '\n')
      for (int k = n(rng); k > 0; --k) noisy += static_cast<char>(ch(rng));
  }
  auto trusted = [](const std::vector<FramedCopy>& v) {
    std::vector<std::string> t;
    for (const auto& f : v)
      if (f.status == FrameStatus::Ok) t.push_back(f.text);
    return t;
  };
  const auto clean = trusted(frame_all(data, {data.size()}));
  EXPECT_EQ(clean.size(), 244u);  // sentences in nmea-rtk.log (wc: 253 lines - 9 comments)
  EXPECT_EQ(trusted(frame_all(noisy, {7, 3, 64})), clean);
}
