#pragma once
// Helpers shared by the NMEA tests: file reading and framing a whole buffer.
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "drivers/nmea/framer.hpp"

namespace trolley::nmea::test {

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

struct FramedCopy {
  std::string text;
  FrameStatus status;
  uint64_t offset;
  bool operator==(const FramedCopy&) const = default;
};

/// Frames `data` pushing the bytes in chunks of the given sizes (cycled); finish() at the end.
inline std::vector<FramedCopy> frame_all(const std::string& data, const std::vector<size_t>& chunks = {1}) {
  Framer f;
  std::vector<FramedCopy> out;
  size_t pos = 0, k = 0;
  while (pos < data.size()) {
    const size_t n = std::min(chunks[k++ % chunks.size()], data.size() - pos);
    for (size_t i = 0; i < n; ++i)
      if (f.push(data[pos + i])) out.push_back({std::string(f.frame().text), f.frame().status, f.frame().offset});
    pos += n;
  }
  if (f.finish()) out.push_back({std::string(f.frame().text), f.frame().status, f.frame().offset});
  return out;
}

}  // namespace trolley::nmea::test
