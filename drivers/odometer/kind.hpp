#pragma once
// The odometer-modbus, odometer-counter and odometer-gpio sensor kinds. ParsedSensor::settings
// holds an odometer::OdometerConfig. See drivers/kind.hpp.
#include "drivers/kind.hpp"
#include "drivers/odometer/odometer.hpp"

namespace trolley::odometer {

const drivers::SensorKind& odometer_modbus_kind();
const drivers::SensorKind& odometer_counter_kind();
const drivers::SensorKind& odometer_gpio_kind();

}  // namespace trolley::odometer
