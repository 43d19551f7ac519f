#pragma once
// Segment files of a run: `segment-NNNNNN.trl` (N = 0, 1, ... six decimal digits), each a 32-byte
// segment header followed by records back to back (docs/log-format.md):
//
//   off size field
//    0   4   magic "TRLS" (u32 0x534C5254)
//    4   2   format_version (kFormatVersion of the writer)
//    6   2   header_size (32; readers skip header_size bytes, so it may grow)
//    8   4   segment_index (N of the file name)
//   12   4   flags (0)
//   16   8   created_unix_ns (CLOCK_REALTIME when the segment was opened)
//   24   4   reserved (0)
//   28   4   CRC32C of bytes 0..27
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace trolley::log {

inline constexpr uint32_t kSegmentMagic = 0x534C5254;  ///< bytes "TRLS" on disk
inline constexpr size_t kSegmentHeaderSize = 32;

struct SegmentHeader {
  uint16_t format_version = 0;
  uint16_t header_size = kSegmentHeaderSize;
  uint32_t segment_index = 0;
  uint32_t flags = 0;
  int64_t created_unix_ns = 0;
};

/// Writes the 32-byte header into `out` (at least kSegmentHeaderSize bytes).
void encode_segment_header(const SegmentHeader& h, std::span<std::byte> out);
enum class SegmentHeaderStatus { Ok, TooShort, BadMagic, BadCrc, BadSize };
/// Checks magic, CRC and header_size (>= 32 and <= in.size()).
SegmentHeaderStatus decode_segment_header(std::span<const std::byte> in, SegmentHeader& h);

/// "segment-000042.trl" for 42.
std::string segment_file_name(uint32_t index);
/// 42 for "segment-000042.trl"; nullopt for any other name.
std::optional<uint32_t> parse_segment_file_name(const std::string& name);

}  // namespace trolley::log
