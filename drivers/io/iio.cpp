#include "drivers/io/iio.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "drivers/io/fd_read.hpp"

namespace trolley::io {

namespace {
bool take_uint(std::string_view& s, unsigned& v) {
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p == s.data()) return false;
  s.remove_prefix(static_cast<size_t>(p - s.data()));
  return true;
}
bool take(std::string_view& s, std::string_view lit) {
  if (s.substr(0, lit.size()) != lit) return false;
  s.remove_prefix(lit.size());
  return true;
}
void set_why(std::string* why, const std::string& text) {
  if (why) *why = text;
}
}  // namespace

std::optional<IioScanType> parse_iio_type(std::string_view text, std::string* why) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.remove_suffix(1);
  const std::string_view orig = text;
  IioScanType t;
  if (take(text, "be:")) t.big_endian = true;
  else if (take(text, "le:")) t.big_endian = false;
  else return set_why(why, "'" + std::string(orig) + "': expected be: or le:"), std::nullopt;
  if (take(text, "s")) t.is_signed = true;
  else if (take(text, "u")) t.is_signed = false;
  else return set_why(why, "'" + std::string(orig) + "': expected s or u"), std::nullopt;
  unsigned bits = 0, storage = 0, repeat = 1, shift = 0;
  if (!take_uint(text, bits) || !take(text, "/") || !take_uint(text, storage))
    return set_why(why, "'" + std::string(orig) + "': expected <bits>/<storagebits>"), std::nullopt;
  if (take(text, "X") && !take_uint(text, repeat))
    return set_why(why, "'" + std::string(orig) + "': expected repeat after X"), std::nullopt;
  if (!take(text, ">>") || !take_uint(text, shift) || !text.empty())
    return set_why(why, "'" + std::string(orig) + "': expected >><shift>"), std::nullopt;
  if (storage != 8 && storage != 16 && storage != 32 && storage != 64)
    return set_why(why, "'" + std::string(orig) + "': storagebits must be 8, 16, 32 or 64"), std::nullopt;
  if (bits == 0 || bits + shift > storage)
    return set_why(why, "'" + std::string(orig) + "': bits + shift exceed storagebits"), std::nullopt;
  if (repeat == 0 || repeat > 255)
    return set_why(why, "'" + std::string(orig) + "': repeat must be 1..255"), std::nullopt;
  t.bits = static_cast<uint8_t>(bits);
  t.storage_bits = static_cast<uint8_t>(storage);
  t.shift = static_cast<uint8_t>(shift);
  t.repeat = static_cast<uint8_t>(repeat);
  return t;
}

int IioScanLayout::find(std::string_view name) const {
  for (size_t i = 0; i < channels.size(); ++i)
    if (channels[i].name == name) return static_cast<int>(i);
  return -1;
}

bool compute_layout(IioScanLayout& layout, std::string* why) {
  if (layout.channels.empty()) return set_why(why, "no enabled scan elements"), false;
  std::sort(layout.channels.begin(), layout.channels.end(),
            [](const IioChannel& a, const IioChannel& b) { return a.index < b.index; });
  size_t bytes = 0, largest = 1;
  layout.timestamp_channel = -1;
  for (size_t i = 0; i < layout.channels.size(); ++i) {
    IioChannel& c = layout.channels[i];
    if (i > 0 && c.index == layout.channels[i - 1].index)
      return set_why(why, c.name + ": scan index " + std::to_string(c.index) + " used twice"), false;
    const size_t len = c.type.storage_bytes();
    bytes = (bytes + len - 1) / len * len;
    c.byte_offset = bytes;
    bytes += len;
    largest = std::max(largest, len);
    if (c.name == "in_timestamp") layout.timestamp_channel = static_cast<int>(i);
  }
  layout.scan_bytes = (bytes + largest - 1) / largest * largest;
  return true;
}

int64_t extract_sample(const IioChannel& ch, std::span<const std::byte> scan, size_t element) {
  const size_t sb = ch.type.storage_bits / 8u;
  const std::byte* p = scan.data() + ch.byte_offset + element * sb;
  uint64_t raw = 0;
  for (size_t i = 0; i < sb; ++i) {
    const size_t k = ch.type.big_endian ? i : sb - 1 - i;  // most significant byte first
    raw = (raw << 8) | static_cast<uint64_t>(p[k]);
  }
  raw >>= ch.type.shift;
  const unsigned bits = ch.type.bits;
  if (bits < 64) {
    raw &= (uint64_t{1} << bits) - 1;
    if (ch.type.is_signed && (raw & (uint64_t{1} << (bits - 1))) != 0) raw |= ~((uint64_t{1} << bits) - 1);
  }
  return static_cast<int64_t>(raw);
}

namespace {
namespace fs = std::filesystem;

bool read_text(const fs::path& p, std::string& out) {
  std::ifstream f(p);
  if (!f) return false;
  std::ostringstream ss;
  ss << f.rdbuf();
  out = ss.str();
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return true;
}

bool write_text(const fs::path& p, const std::string& text, std::string& error) {
  std::ofstream f(p);
  if (!f || !(f << text << '\n') || !f.flush()) {
    error = p.string() + ": cannot write '" + text + "'";
    return false;
  }
  return true;
}

/// "<ch>_<attr>" or the shared "<type>_<attr>" (in_voltage0 → in_voltage).
bool read_attr(const fs::path& dir, const std::string& ch, const std::string& attr, double& v) {
  std::string text;
  std::string shared = ch;
  while (!shared.empty() && std::isdigit(static_cast<unsigned char>(shared.back()))) shared.pop_back();
  if (!read_text(dir / (ch + "_" + attr), text) && !read_text(dir / (shared + "_" + attr), text)) return false;
  try {
    v = std::stod(text);
    return true;
  } catch (...) {
    return false;
  }
}
}  // namespace

bool read_iio_layout(const std::string& sysfs_dir, IioScanLayout& layout, std::string& error) {
  layout = {};
  const fs::path dir(sysfs_dir);
  const fs::path se = dir / "scan_elements";
  std::error_code ec;
  fs::directory_iterator it(se, ec);
  if (ec) {
    error = se.string() + ": " + ec.message();
    return false;
  }
  for (const auto& entry : it) {
    const std::string file = entry.path().filename().string();
    if (file.size() <= 3 || file.compare(file.size() - 3, 3, "_en") != 0) continue;
    const std::string ch = file.substr(0, file.size() - 3);
    std::string en, idx, type;
    if (!read_text(entry.path(), en)) continue;
    if (en != "1") continue;
    if (!read_text(se / (ch + "_index"), idx) || !read_text(se / (ch + "_type"), type)) {
      error = (se / ch).string() + ": missing _index or _type";
      return false;
    }
    IioChannel c;
    c.name = ch;
    std::string why;
    const auto t = parse_iio_type(type, &why);
    if (!t) {
      error = (se / (ch + "_type")).string() + ": " + why;
      return false;
    }
    c.type = *t;
    const auto [p, fe] = std::from_chars(idx.data(), idx.data() + idx.size(), c.index);
    if (fe != std::errc() || p != idx.data() + idx.size()) {
      error = (se / (ch + "_index")).string() + ": not an integer: '" + idx + "'";
      return false;
    }
    read_attr(dir, ch, "scale", c.scale);
    read_attr(dir, ch, "offset", c.offset);
    layout.channels.push_back(std::move(c));
  }
  std::string why;
  if (!compute_layout(layout, &why)) {
    error = se.string() + ": " + why;
    return false;
  }
  return true;
}

IioBuffer::~IioBuffer() { close(); }

bool IioBuffer::open(const IioConfig& config, std::string& error) {
  close();
  config_ = config;
  const fs::path dir(config.sysfs_dir);
  if (config.manage_buffer) {
    std::string ignored;
    write_text(dir / "buffer" / "enable", "0", ignored);  // layout changes need a stopped buffer
    if (!config.channels.empty()) {
      std::error_code ec;
      for (const auto& entry : fs::directory_iterator(dir / "scan_elements", ec)) {
        const std::string file = entry.path().filename().string();
        if (file.size() <= 3 || file.compare(file.size() - 3, 3, "_en") != 0) continue;
        const std::string ch = file.substr(0, file.size() - 3);
        const bool want = std::find(config.channels.begin(), config.channels.end(), ch) != config.channels.end() ||
                          (ch == "in_timestamp" && config.enable_timestamp);
        if (!write_text(entry.path(), want ? "1" : "0", error)) return false;
      }
      if (ec) {
        error = (dir / "scan_elements").string() + ": " + ec.message();
        return false;
      }
    }
    if (config.enable_timestamp && fs::exists(dir / "current_timestamp_clock") &&
        !write_text(dir / "current_timestamp_clock", "monotonic", error))
      return false;
  }
  if (!read_iio_layout(config.sysfs_dir, layout_, error)) return false;
  for (const std::string& want : config.channels)
    if (layout_.find(want) < 0) {
      error = config.sysfs_dir + ": channel " + want + " not enabled / not present";
      return false;
    }
  if (config.manage_buffer) {
    if (!write_text(dir / "buffer" / "length", std::to_string(config.buffer_length), error)) return false;
    if (!write_text(dir / "buffer" / "enable", "1", error)) return false;
  }
  const int fd = ::open(config.device.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    error = detail::errno_text(("open " + config.device).c_str(), errno);
    return false;
  }
  fd_ = fd;
  pending_.assign(layout_.scan_bytes, std::byte{0});
  pending_len_ = 0;
  return true;
}

void IioBuffer::close() {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
  if (config_.manage_buffer) {
    std::string ignored;
    write_text(std::filesystem::path(config_.sysfs_dir) / "buffer" / "enable", "0", ignored);
  }
}

IioBuffer::Status IioBuffer::read(std::span<std::byte> buf, size_t& scans, HostTime& t_read, Duration timeout,
                                  std::string& error) {
  scans = 0;
  const size_t sb = layout_.scan_bytes;
  if (fd_ < 0) {
    error = "not open";
    return Status::Closed;
  }
  if (buf.size() < sb) {
    error = "buffer smaller than one scan";
    return Status::Error;
  }
  // Put the partial scan from last time at the front, then read behind it.
  std::memcpy(buf.data(), pending_.data(), pending_len_);
  const size_t room = buf.size() / sb * sb - pending_len_;
  const ReadResult r = detail::poll_read(fd_, buf.subspan(pending_len_, room), timeout, Duration{});
  switch (r.status) {
    case ReadResult::Status::Timeout: return Status::Timeout;
    case ReadResult::Status::Closed: error = r.error; return Status::Closed;
    case ReadResult::Status::Error: error = r.error; return Status::Error;
    case ReadResult::Status::Data: break;
  }
  t_read = r.read_return_time;
  const size_t total = pending_len_ + r.bytes;
  scans = total / sb;
  pending_len_ = total - scans * sb;
  std::memcpy(pending_.data(), buf.data() + scans * sb, pending_len_);
  return scans > 0 ? Status::Scans : Status::Timeout;
}

}  // namespace trolley::io
