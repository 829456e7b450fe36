// ParoLab controller firmware for the Arduino Mega 2560: line protocol v2
// (app/hardware/PROTOCOL.md) at 115200 8N1, PID per joint at 500 Hz, joint limits, a 300 ms
// host watchdog and a latched stop. The logic is in controller.cpp (also built for the host
// by ../host/sim.cpp and tested there); this file only wires it to the board.
//
// SAFETY: this is a protective stop only. The actuator supply must go through a hard-wired
// emergency stop (IEC 60204-1 stop category 0 or 1) that does not depend on this code.
#include <Arduino.h>
#include <avr/wdt.h>

#include "board.h"
#define PAROLAB_BOARD
#include "controller.h"
#include "robot_config.h"

using parolab::Controller;
using parolab::Writer;

static Controller controller(PAROLAB_ROBOT, kJoints, PAROLAB_JOINTS, kGainBounds);
static char line[parolab::kMaxLine + 1];
static size_t line_len = 0;
static bool line_too_long = false;
static char reply[parolab::kMaxLine + 8];
static float measured[PAROLAB_JOINTS];
static float duty[PAROLAB_JOINTS];
static uint32_t last_tick_us = 0;
const uint32_t kTickUs = 2000;

// ---------------------------------------------------------------- encoders (x2 decoding)
const uint8_t kMaxEncoders = 6;  // external interrupt pins 2, 3, 18, 19, 20, 21
static volatile long counts[kMaxEncoders];
static uint8_t enc_a[kMaxEncoders];
static uint8_t enc_b[kMaxEncoders];
static int8_t enc_of_joint[PAROLAB_JOINTS];

template <uint8_t K>
static void encoderIsr() {
  if (digitalRead(enc_a[K]) == digitalRead(enc_b[K])) {
    counts[K] = counts[K] + 1;
  } else {
    counts[K] = counts[K] - 1;
  }
}

static void (*const kEncoderIsrs[kMaxEncoders])() = {encoderIsr<0>, encoderIsr<1>, encoderIsr<2>,
                                          encoderIsr<3>, encoderIsr<4>, encoderIsr<5>};

// ---------------------------------------------------------------- I/O

static void readJoints() {
  for (uint8_t i = 0; i < PAROLAB_JOINTS; ++i) {
    const Wiring& w = kWiring[i];
    if (w.sensor == SENSOR_POT) {
      float adc = (float)analogRead(w.pin);
      measured[i] = kJoints[i].lo + (adc - w.a) / (w.b - w.a) * (kJoints[i].hi - kJoints[i].lo);
    } else {
      noInterrupts();
      long c = counts[enc_of_joint[i]];
      interrupts();
      measured[i] = kHome[i] + (float)c / w.a;
    }
  }
}

static void writeDrives() {
  for (uint8_t i = 0; i < PAROLAB_JOINTS; ++i) {
    float d = controller.armed() ? duty[i] : 0.0f;
    digitalWrite(kWiring[i].dir, d >= 0 ? HIGH : LOW);
    analogWrite(kWiring[i].pwm, (int)(fabs(d) * 255.0f + 0.5f));
  }
}

static void allOff() {
  for (uint8_t i = 0; i < PAROLAB_JOINTS; ++i) {
    duty[i] = 0;
    analogWrite(kWiring[i].pwm, 0);
  }
}

static void sendReply(Writer& out) {
  size_t n = out.finish();
  if (n == 0) return;  // cannot happen with kMaxJoints and 4 decimals; never send a torn line
  Serial.write((const uint8_t*)out.data(), n);
}

// ---------------------------------------------------------------- Arduino entry points

void setup() {
  uint8_t k = 0;
  for (uint8_t i = 0; i < PAROLAB_JOINTS; ++i) {
    const Wiring& w = kWiring[i];
    pinMode(w.pwm, OUTPUT);
    pinMode(w.dir, OUTPUT);
    analogWrite(w.pwm, 0);
    enc_of_joint[i] = -1;
    if (w.sensor == SENSOR_ENCODER && k < kMaxEncoders) {
      enc_a[k] = w.pin;
      enc_b[k] = w.pin_b;
      pinMode(w.pin, INPUT_PULLUP);
      pinMode(w.pin_b, INPUT_PULLUP);
      attachInterrupt(digitalPinToInterrupt(w.pin), kEncoderIsrs[k], CHANGE);
      enc_of_joint[i] = (int8_t)k++;
    }
  }
  Serial.begin(115200);  // 8N1
  readJoints();
  for (uint8_t i = 0; i < PAROLAB_JOINTS; ++i) controller.setMeasured(i, measured[i]);
  last_tick_us = micros();
#ifndef PAROLAB_NO_HW_WATCHDOG
  // The AVR's own watchdog resets the board if this loop ever hangs (after a reset every pin
  // is an input: the amplifier board must pull its PWM inputs low). Old Mega 2560 bootloaders
  // loop on a watchdog reset; build with -DPAROLAB_NO_HW_WATCHDOG for those.
  wdt_enable(WDTO_120MS);
#endif
}

void loop() {
#ifndef PAROLAB_NO_HW_WATCHDOG
  wdt_reset();
#endif
  // control tick first, then input: a late frame never feeds an expired host watchdog
  uint32_t now = micros();
  if ((uint32_t)(now - last_tick_us) >= kTickUs) {
    float dt = (float)(now - last_tick_us) * 1e-6f;
    last_tick_us = now;
    readJoints();
    controller.tick(millis(), dt, measured, duty);
    writeDrives();
  }
  // at most 64 bytes per pass, so a flood of input never starves the control tick
  for (uint8_t budget = 64; budget > 0 && Serial.available() > 0; --budget) {
    int c = Serial.read();
    if (c == '\n') {
      Writer out(reply, sizeof reply);
      if (line_too_long) {
        Controller::tooLong(out);
      } else {
        line[line_len] = 0;
        controller.handle(line, millis(), out);
      }
      if (!controller.armed()) allOff();  // a STOP takes effect before its reply is sent
      sendReply(out);
      line_len = 0;
      line_too_long = false;
    } else if (line_len < parolab::kMaxLine - 1) {
      line[line_len++] = (char)c;
    } else {
      line_too_long = true;
    }
  }
}
