#pragma once
// Internal to trolley::estimation: the measurement update of one epoch (5.65)-(5.71) with the
// Mahalanobis gate (absolute_model.hpp, Gating) and the counts of FilterStats.
#include <cstdint>

#include "processing/estimation/detail/kernels.hpp"

namespace trolley::estimation::detail {

struct GateState {
  int consecutive[kObservationGroups] = {};
};

enum class Verdict { Use, Reject, Force };


struct UpdateContext {
  const AbsoluteModelParams* p;
  FilterStats* stats;
  GateState gate;
  double l0 = 0.0;
};

/// All observations of epoch o into (x, P); `used` / `rejected` get the groups' bits.
void update_epoch(UpdateContext& c, const EpochObservations& o, StateVector& x, Cov& P, uint8_t& used, uint8_t& rejected);

}  // namespace trolley::estimation::detail
