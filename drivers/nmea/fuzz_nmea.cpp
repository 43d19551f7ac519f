// libFuzzer target: arbitrary bytes through the framer (in arbitrary read sizes) and every frame
// through the decoder and the epoch assembler. Checks the codec's invariants, not just "no crash".
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "drivers/nmea/epoch.hpp"
#include "drivers/nmea/framer.hpp"
#include "drivers/nmea/sentences.hpp"

using namespace trolley;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  nmea::Framer framer;
  nmea::EpochAssembler epochs({0, GpsTime::from_ns(int64_t{1400000000} * 1000000000)});
  uint64_t frames = 0;
  auto on_frame = [&](const nmea::Frame& f) {
    ++frames;
    if (f.text.size() > nmea::kMaxSentenceChars || f.text.empty() || (f.text[0] != '$' && f.text[0] != '!'))
      std::abort();
    if (f.offset >= framer.offset()) std::abort();
    const nmea::Decoded d = nmea::decode(f.text);
    if (!d.ok() && d.supported()) std::abort();  // a failed decode must not leak a message
    if (d.ok()) {
      (void)epochs.time_message(d.message);
      if (epochs.add(d.message, HostTime::from_ns(static_cast<int64_t>(f.offset)))) (void)epochs.fix();
    }
  };
  for (size_t i = 0; i < size; ++i)
    if (framer.push(data[i])) on_frame(framer.frame());
  if (framer.finish()) on_frame(framer.frame());
  (void)epochs.flush();
  const auto& c = framer.counters();
  if (c.bytes != size || c.frames != frames) std::abort();
  if (c.ok + c.no_checksum + c.bad_checksum + c.too_long + c.truncated + c.bad_character != c.frames) std::abort();
  return 0;
}
