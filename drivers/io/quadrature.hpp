#pragma once
// Userspace 4× quadrature decoder for an encoder whose A and B lines are GPIO inputs with
// both-edge events. Pure: no I/O, no allocation.
//
// Convention: "forward" is A leading B, i.e. the state (A,B) runs 00 → 10 → 11 → 01 → 00.
// With one line changing per edge, the direction follows from the state before the edge:
//   an edge on A is forward when A == B before it, an edge on B is forward when A != B.
// An edge that reports the level the line already had means the opposite edge was lost (queue
// overflow, too high a rate): it is counted in `missed()` and gives no step, because the
// direction of the lost pair is unknown.
//
// Rate limit: the decoder itself costs a few ns per edge; the limit is the GPIO event path. See
// drivers/odometer/README.md: 10 000 edges/s per encoder is the supported rate.
#include <cstdint>

namespace trolley::io {

class QuadratureDecoder {
 public:
  /// Sets the line levels (read once at start) and clears nothing else.
  void set_levels(bool a, bool b) { a_ = a; b_ = b; }
  /// One edge: `line` 0 = A, 1 = B, `level` = the line's new level. Returns +1, -1 or 0
  /// (0 = missed edge, counted).
  int edge(int line, bool level) {
    bool& l = line == 0 ? a_ : b_;
    if (l == level) {
      ++missed_;
      return 0;
    }
    const bool forward = line == 0 ? (a_ == b_) : (a_ != b_);
    l = level;
    if (forward) {
      ++forward_;
      return 1;
    }
    ++backward_;
    return -1;
  }
  uint64_t forward() const { return forward_; }
  uint64_t backward() const { return backward_; }
  uint64_t missed() const { return missed_; }
  bool a() const { return a_; }
  bool b() const { return b_; }

 private:
  bool a_ = false, b_ = false;
  uint64_t forward_ = 0, backward_ = 0, missed_ = 0;
};

}  // namespace trolley::io
