#pragma once
// The adc-modbus and adc-iio sensor kinds. ParsedSensor::settings holds an adc::AdcConfig.
// See drivers/kind.hpp and docs/adding-a-sensor.md (this family is its worked example).
#include "drivers/adc/adc.hpp"
#include "drivers/kind.hpp"

namespace trolley::adc {

const drivers::SensorKind& adc_modbus_kind();
const drivers::SensorKind& adc_iio_kind();

}  // namespace trolley::adc
