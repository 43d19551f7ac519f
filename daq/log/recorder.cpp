#include "daq/log/recorder.hpp"

#include <chrono>

namespace trolley::log {

Recorder::Recorder(RunWriter& writer, std::vector<RingSink*> sinks, RecorderOptions options)
    : writer_(writer), sinks_(std::move(sinks)), opt_(options) {
  if (opt_.batch_records == 0) opt_.batch_records = 1;
}

Recorder::~Recorder() { stop(); }

void Recorder::start() {
  if (thread_.joinable()) return;
  thread_ = std::jthread([this](std::stop_token st) { run(st); });
}

void Recorder::stop() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
}

size_t Recorder::drain_once() {
  size_t moved = 0;
  uint64_t recs = 0, bytes = 0, discarded = 0;
  for (RingSink* s : sinks_) {
    moved += s->ring().drain(
        [&](const RecordHeader& h, std::span<const std::byte> payload) {
          if (writer_.append(h, payload)) {
            ++recs;
            bytes += payload.size();
          } else {
            ++discarded;
          }
        },
        opt_.batch_records);
  }
  // Single writer thread: plain load + store.
  records_.store(records_.load(std::memory_order_relaxed) + recs, std::memory_order_relaxed);
  bytes_.store(bytes_.load(std::memory_order_relaxed) + bytes, std::memory_order_relaxed);
  discarded_.store(discarded_.load(std::memory_order_relaxed) + discarded, std::memory_order_relaxed);
  passes_.store(passes_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  return moved;
}

void Recorder::run(std::stop_token st) {
  while (!st.stop_requested()) {
    const size_t moved = drain_once();
    writer_.poll();
    if (moved == 0) std::this_thread::sleep_for(std::chrono::nanoseconds(opt_.idle_sleep.ns()));
  }
  while (drain_once() > 0) {
  }
  if (writer_.state() == WriterState::Open) writer_.flush();
}

RecorderCounters Recorder::counters() const {
  RecorderCounters c;
  c.records = records_.load(std::memory_order_relaxed);
  c.bytes = bytes_.load(std::memory_order_relaxed);
  c.discarded_records = discarded_.load(std::memory_order_relaxed);
  c.passes = passes_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace trolley::log
