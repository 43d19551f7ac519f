#pragma once
// Linux IIO buffered capture (/dev/iio:deviceN) described by sysfs
// (/sys/bus/iio/devices/iio:deviceN/scan_elements/): per channel `<ch>_en`, `<ch>_index` and
// `<ch>_type`, the type being "[be|le]:[s|u]<bits>/<storagebits>[X<repeat>]>><shift>", e.g.
// "le:s12/16>>4". A scan is the enabled channels in index order, each aligned to its own storage
// size (storagebits/8 × repeat), the scan padded to the largest element (kernel
// iio_compute_scan_bytes). A sample is (storage >> shift) masked to `bits`, sign-extended when
// 's'. Volts = (sample + <ch>_offset) × <ch>_scale / 1000 (voltage scale is mV per LSB,
// Documentation/ABI/testing/sysfs-bus-iio).
//
// The parsing and scan decoding are pure; IioBuffer adds the sysfs and device I/O, which tests
// point at a fake sysfs tree in a temporary directory and a FIFO.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "timing/time.hpp"

namespace trolley::io {

struct IioScanType {
  bool big_endian = false;
  bool is_signed = false;
  uint8_t bits = 0;           ///< real bits, 1..64
  uint8_t storage_bits = 0;   ///< 8, 16, 32 or 64
  uint8_t shift = 0;
  uint8_t repeat = 1;
  size_t storage_bytes() const { return static_cast<size_t>(storage_bits / 8) * repeat; }
};

/// Parses a scan_elements type string. nullopt with `why` set on malformed input.
std::optional<IioScanType> parse_iio_type(std::string_view text, std::string* why = nullptr);

struct IioChannel {
  std::string name;           ///< e.g. "in_voltage0", "in_timestamp"
  int index = 0;              ///< scan index (order in the scan)
  IioScanType type;
  double scale = 1.0;         ///< <ch>_scale (or the shared in_voltage_scale), mV per LSB
  double offset = 0.0;        ///< <ch>_offset (or shared), LSB
  size_t byte_offset = 0;     ///< position in the scan (set by compute_layout)
};

struct IioScanLayout {
  std::vector<IioChannel> channels;  ///< enabled channels in index order
  size_t scan_bytes = 0;
  int timestamp_channel = -1;        ///< index into `channels` of in_timestamp, -1 if none
  /// Position of the channel called `name`, -1 if absent.
  int find(std::string_view name) const;
};

/// Sorts by index and assigns byte offsets and the padded scan size. False if empty or if two
/// channels share an index.
bool compute_layout(IioScanLayout& layout, std::string* why = nullptr);

/// The value of element `element` (< repeat) of channel `ch` in one scan (`scan` holds at least
/// layout.scan_bytes bytes): shifted, masked, sign-extended.
int64_t extract_sample(const IioChannel& ch, std::span<const std::byte> scan, size_t element = 0);

/// Reads scan_elements of the device sysfs directory (…/iio:deviceN). Only channels whose
/// `_en` reads 1 are in the layout; scales/offsets are read from the device directory.
bool read_iio_layout(const std::string& sysfs_dir, IioScanLayout& layout, std::string& error);

struct IioConfig {
  std::string device = "/dev/iio:device0";
  std::string sysfs_dir = "/sys/bus/iio/devices/iio:device0";
  std::vector<std::string> channels;  ///< channels to enable, e.g. {"in_voltage0", ...}; empty = keep
  bool enable_timestamp = true;       ///< also enable in_timestamp (set to CLOCK_MONOTONIC)
  uint32_t buffer_length = 64;        ///< scans the kernel buffer holds
  bool manage_buffer = true;          ///< write the _en files, buffer/length and buffer/enable
};

/// A buffered IIO device: configures sysfs, opens the character device, reads whole scans.
class IioBuffer {
 public:
  IioBuffer() = default;
  ~IioBuffer();
  IioBuffer(const IioBuffer&) = delete;
  IioBuffer& operator=(const IioBuffer&) = delete;

  bool open(const IioConfig& config, std::string& error);
  void close();
  bool is_open() const { return fd_ >= 0; }
  const IioScanLayout& layout() const { return layout_; }

  enum class Status { Scans, Timeout, Closed, Error };
  /// Waits up to `timeout` and reads whole scans into `buf` (bytes = scans × scan_bytes);
  /// a partial scan is kept for the next call. `t_read` = CLOCK_MONOTONIC after read().
  Status read(std::span<std::byte> buf, size_t& scans, HostTime& t_read, Duration timeout, std::string& error);

 private:
  IioConfig config_;
  IioScanLayout layout_;
  int fd_ = -1;
  std::vector<std::byte> pending_;
  size_t pending_len_ = 0;
};

}  // namespace trolley::io
