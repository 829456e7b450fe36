// The controller's state machine: protocol verbs, per-joint PID on a rate-limited set-point,
// joint limits, the 300 ms host watchdog and the latched stop. Hardware-free: the board code
// passes measured positions in and receives duties (-1..1) out, so the same logic runs on the
// Arduino Mega 2560 (parolab.ino) and on the host (../host/sim.cpp, used by the tests).
#pragma once

#include <stdint.h>

#include "protocol.h"

namespace parolab {

const uint32_t kWatchdogMs = 300;
const float kRangeMargin = 0.02f;  // measured position may leave the limits by 2 % of the range
const float kDutyPerVmax = 1.0f / 1.5f;  // full duty drives an actuator at 1.5 vmax
const uint8_t kMaxJoints = 12;

struct JointConfig {
  const char* name;
  float lo, hi;  // limits, robot units (robots/<robot>.py)
  float vmax;    // units/s
  float kp, ki, kd;  // default gains: PID output in units/s per unit of error
};

// Protective upper bounds on the PID gains (robot_config.h kGainBounds, generated from
// app/hardware/profile.py GAIN_BOUNDS): PID requests outside them are refused on the board
// itself, so a host that skips its own check cannot apply kp = 1e308.
struct GainBounds {
  float kp, ki, kd;
};

enum Fault : uint8_t { FAULT_NONE, FAULT_BOOT, FAULT_STOP, FAULT_WATCHDOG, FAULT_RANGE };

class Controller {
 public:
  Controller(const char* robot, const JointConfig* config, uint8_t n, const GainBounds& bounds);

  // Answers one request line (NUL-terminated, no newline; modified in place) into `out`;
  // the caller sends out.finish() bytes.
  void handle(char* line, uint32_t now_ms, Writer& out);
  // The reply to a line longer than kMaxLine.
  static void tooLong(Writer& out);
  // One control period: measured positions in, duties out (all 0 unless armed).
  void tick(uint32_t now_ms, float dt, const float* measured, float* duty);

  bool armed() const { return armed_; }
  Fault fault() const { return fault_; }
  const char* faultName() const;
  uint8_t size() const { return n_; }
  float target(uint8_t i) const { return target_[i]; }
  // Seeds the measured positions (before the first tick).
  void setMeasured(uint8_t i, float q) { q_[i] = target_[i] = setpoint_[i] = q; }
  uint32_t lastWatchdogLatency() const { return watchdog_latency_ms_; }

 private:
  void stop(Fault f, uint8_t index);
  void writeFault(Writer& out) const;
  bool dispatch(const Request& r, Writer& out);

  const char* robot_;
  const JointConfig* config_;
  uint8_t n_;
  bool armed_;
  Fault fault_;
  uint8_t fault_index_;
  uint32_t last_frame_ms_;
  uint32_t watchdog_latency_ms_;
  float q_[kMaxJoints];
  float target_[kMaxJoints];
  float setpoint_[kMaxJoints];
  float integral_[kMaxJoints];
  float last_error_[kMaxJoints];
  float kp_[kMaxJoints], ki_[kMaxJoints], kd_[kMaxJoints];
  GainBounds bounds_;
};

}  // namespace parolab
