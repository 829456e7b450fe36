// Wiring of one joint on the Arduino Mega 2560 (the table itself is in robot_config.h).
#pragma once

#include <stdint.h>

enum Sensor : uint8_t { SENSOR_POT, SENSOR_ENCODER };

struct Wiring {
  Sensor sensor;
  uint8_t pin;    // analog input (pot) or external-interrupt pin of channel A (encoder)
  uint8_t pin_b;  // encoder channel B (digital input); unused for a pot
  uint8_t pwm;    // PWM output to the amplifier (duty magnitude)
  uint8_t dir;    // direction output (HIGH = positive duty)
  float a;        // encoder: counts per joint unit; pot: ADC reading at the joint minimum
  float b;        // pot: ADC reading at the joint maximum
};
