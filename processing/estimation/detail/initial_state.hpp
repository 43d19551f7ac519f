#pragma once
// Internal to trolley::estimation: where the filters start.
#include <span>

#include "processing/estimation/absolute_model.hpp"

namespace trolley::estimation::detail {

/// The first finite odometer reading of the epochs (l_0 of the odometer observation), 0 without one.
double odometer_origin(std::span<const EpochObservations> e);

}  // namespace trolley::estimation::detail
