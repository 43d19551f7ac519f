#include "daq/log/segment.hpp"

#include <cstdio>
#include <cstring>

#include "daq/log/records.hpp"

namespace trolley::log {

void encode_segment_header(const SegmentHeader& h, std::span<std::byte> out) {
  std::byte* p = out.data();
  std::memset(p, 0, kSegmentHeaderSize);
  const uint32_t magic = kSegmentMagic;
  const uint16_t size = kSegmentHeaderSize;
  std::memcpy(p + 0, &magic, 4);
  std::memcpy(p + 4, &h.format_version, 2);
  std::memcpy(p + 6, &size, 2);
  std::memcpy(p + 8, &h.segment_index, 4);
  std::memcpy(p + 12, &h.flags, 4);
  std::memcpy(p + 16, &h.created_unix_ns, 8);
  const uint32_t crc = crc32c({p, 28});
  std::memcpy(p + 28, &crc, 4);
}

SegmentHeaderStatus decode_segment_header(std::span<const std::byte> in, SegmentHeader& h) {
  if (in.size() < kSegmentHeaderSize) return SegmentHeaderStatus::TooShort;
  const std::byte* p = in.data();
  uint32_t magic, crc;
  std::memcpy(&magic, p, 4);
  if (magic != kSegmentMagic) return SegmentHeaderStatus::BadMagic;
  std::memcpy(&crc, p + 28, 4);
  if (crc != crc32c({p, 28})) return SegmentHeaderStatus::BadCrc;
  std::memcpy(&h.format_version, p + 4, 2);
  std::memcpy(&h.header_size, p + 6, 2);
  std::memcpy(&h.segment_index, p + 8, 4);
  std::memcpy(&h.flags, p + 12, 4);
  std::memcpy(&h.created_unix_ns, p + 16, 8);
  if (h.header_size < kSegmentHeaderSize || h.header_size > in.size()) return SegmentHeaderStatus::BadSize;
  return SegmentHeaderStatus::Ok;
}

std::string segment_file_name(uint32_t index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "segment-%06u.trl", index);
  return buf;
}

std::optional<uint32_t> parse_segment_file_name(const std::string& name) {
  constexpr std::string_view prefix = "segment-", suffix = ".trl";
  if (name.size() < prefix.size() + 6 + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return std::nullopt;
  const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  if (digits.size() > 9) return std::nullopt;
  uint32_t v = 0;
  for (char c : digits) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + static_cast<uint32_t>(c - '0');
  }
  return v;
}

}  // namespace trolley::log
