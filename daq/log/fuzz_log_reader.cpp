// libFuzzer target: any bytes as a segment file (with and without the segment header) must parse
// without crashing, reading out of bounds or looping, and every byte must be accounted for.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "daq/log/reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const std::byte> in(reinterpret_cast<const std::byte*>(data), size);
  for (bool header : {true, false}) {
    trolley::log::SegmentParser p(in, header);
    trolley::log::RecordView v;
    uint64_t good_bytes = 0, n = 0;
    uint64_t last_offset = 0;
    while (p.next(v)) {
      // Records come in strictly increasing offsets, lie inside the input and re-verify.
      if (n++ > 0 && v.offset <= last_offset) std::abort();
      last_offset = v.offset;
      const size_t len = trolley::log::encoded_size(v.payload.size());
      if (v.offset + len > size) std::abort();
      trolley::log::RecordHeader h;
      std::span<const std::byte> pl;
      size_t used = 0;
      if (trolley::log::decode_record(in.subspan(v.offset), h, pl, used) != trolley::log::DecodeStatus::Ok) std::abort();
      good_bytes += len;
    }
    const auto& st = p.stats();
    const uint64_t head = header && st.bad_segment_headers == 0 && st.truncated_tail_bytes != size
                              ? (size >= trolley::log::kSegmentHeaderSize ? p.header().header_size : 0)
                              : 0;
    // Header + good records + corrupt + truncated == the whole input.
    if (size > 0 && head + good_bytes + st.corrupt_bytes + st.truncated_tail_bytes != size) std::abort();
    if (st.good_records != n) std::abort();
  }
  return 0;
}
