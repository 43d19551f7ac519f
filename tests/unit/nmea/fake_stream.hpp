#pragma once
// For NmeaDriver tests: a scripted io::ByteStream (deterministic reads with given first-byte
// times, timeouts, unplugs and open failures) and a RecordSink that keeps every record.
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <string>
#include <thread>

#include <vector>

#include "daq/log/sink.hpp"
#include "drivers/io/stream.hpp"

namespace trolley::nmea::test {

struct Rec {
  log::RecordType type;
  HostTime host;
  std::vector<std::byte> payload;
};

class RecordingSink final : public log::RecordSink {
 public:
  bool push(log::RecordType type, HostTime t, std::span<const std::byte> payload, uint32_t) override {
    std::lock_guard lock(m_);
    recs_.push_back({type, t, {payload.begin(), payload.end()}});
    return true;
  }
  std::vector<Rec> of(log::RecordType t) const {
    std::lock_guard lock(m_);
    std::vector<Rec> out;
    for (const auto& r : recs_)
      if (r.type == t) out.push_back(r);
    return out;
  }
  std::vector<Rec> all() const {
    std::lock_guard lock(m_);
    return recs_;
  }

 private:
  mutable std::mutex m_;
  std::vector<Rec> recs_;
};

/// A ByteStream replaying a script; when the script is drained it reports Timeout and sets done.
class FakeStream final : public io::ByteStream {
 public:
  struct Step {
    enum Kind { Data, Timeout, Closed, OpenFail } kind;
    std::string bytes;
    HostTime first_byte_time;
  };
  explicit FakeStream(std::deque<Step> script) : script_(std::move(script)) {}
  bool open(std::string& error) override {
    std::lock_guard lock(m_);
    if (!script_.empty() && script_.front().kind == Step::OpenFail) {
      script_.pop_front();
      error = "ENOENT (scripted)";
      return false;
    }
    open_ = true;
    ++opens;
    return true;
  }
  void close() override { open_ = false; }
  bool is_open() const override { return open_; }
  io::ReadResult read(std::span<std::byte> buf, Duration) override {
    io::ReadResult r;
    std::unique_lock lock(m_);
    if (script_.empty()) {
      done = true;
      cv_.notify_all();
      lock.unlock();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      r.status = io::ReadResult::Status::Timeout;
      return r;
    }
    Step s = script_.front();
    if (s.kind == Step::Data && s.bytes.size() > buf.size()) {  // deliver in buffer-sized pieces
      script_.front().bytes.erase(0, buf.size());
      script_.front().first_byte_time = s.first_byte_time + Duration::from_us(87) * static_cast<int64_t>(buf.size());
      s.bytes.resize(buf.size());
    } else {
      script_.pop_front();
    }
    switch (s.kind) {
      case Step::Data:
        std::memcpy(buf.data(), s.bytes.data(), s.bytes.size());
        r.status = io::ReadResult::Status::Data;
        r.bytes = s.bytes.size();
        r.first_byte_time = s.first_byte_time;
        r.read_return_time = s.first_byte_time;
        return r;
      case Step::Closed:
        r.status = io::ReadResult::Status::Closed;
        r.error = "read: EIO (scripted unplug)";
        return r;
      default:
        r.status = io::ReadResult::Status::Timeout;
        return r;
    }
  }
  bool write(std::span<const std::byte>, std::string&) override { return true; }
  std::string describe() const override { return "fake"; }
  void wait_done() {
    std::unique_lock lock(m_);
    cv_.wait(lock, [&] { return done; });
  }
  int opens = 0;
  bool done = false;

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::deque<Step> script_;
  bool open_ = false;
};

}  // namespace trolley::nmea::test
