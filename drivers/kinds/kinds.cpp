#include "drivers/kinds/kinds.hpp"

#include "drivers/adc/kind.hpp"
#include "drivers/nmea/kind.hpp"
#include "drivers/odometer/kind.hpp"

namespace trolley::drivers {

const std::vector<const SensorKind*>& sensor_kinds() {
  // The registration list: one line per kind; its family's kind.cpp declares everything else.
  static const std::vector<const SensorKind*> kinds = {
      &nmea::nmea_gps_kind(),
      &adc::adc_modbus_kind(),
      &adc::adc_iio_kind(),
      &odometer::odometer_modbus_kind(),
      &odometer::odometer_counter_kind(),
      &odometer::odometer_gpio_kind(),
  };
  return kinds;
}

}  // namespace trolley::drivers
