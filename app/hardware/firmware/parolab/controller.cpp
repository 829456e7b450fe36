#include "controller.h"

#include <string.h>

namespace parolab {

Controller::Controller(const char* robot, const JointConfig* config, uint8_t n,
                       const GainBounds& bounds)
    : robot_(robot),
      config_(config),
      n_(n > kMaxJoints ? kMaxJoints : n),
      armed_(false),
      fault_(FAULT_BOOT),
      fault_index_(0),
      last_frame_ms_(0),
      watchdog_latency_ms_(0),
      bounds_(bounds) {
  for (uint8_t i = 0; i < n_; ++i) {
    q_[i] = target_[i] = setpoint_[i] = 0.5f * (config[i].lo + config[i].hi);
    integral_[i] = last_error_[i] = 0;
    kp_[i] = config[i].kp;
    ki_[i] = config[i].ki;
    kd_[i] = config[i].kd;
  }
}

void Controller::stop(Fault f, uint8_t index) {
  armed_ = false;
  fault_ = f;
  fault_index_ = index;
  for (uint8_t i = 0; i < n_; ++i) integral_[i] = 0;
}

const char* Controller::faultName() const {
  static const char* const names[] = {"NONE", "BOOT", "STOP", "WATCHDOG", "RANGE"};
  return names[fault_];
}

void Controller::writeFault(Writer& out) const {
  switch (fault_) {
    case FAULT_NONE: out.word("NONE"); break;
    case FAULT_BOOT: out.word("BOOT"); break;
    case FAULT_STOP: out.word("STOP"); break;
    case FAULT_WATCHDOG: out.word("WATCHDOG"); break;
    case FAULT_RANGE: {
      char w[12] = "RANGE";
      uint8_t i = fault_index_, k = 5;
      if (i >= 100) w[k++] = '0' + i / 100;
      if (i >= 10) w[k++] = '0' + (i / 10) % 10;
      w[k++] = '0' + i % 10;
      w[k] = 0;
      out.word(w);
      break;
    }
  }
}

void Controller::tooLong(Writer& out) {
  out.word("-");
  out.word("ERR");
  out.word("LONG");
}

void Controller::handle(char* line, uint32_t now_ms, Writer& out) {
  Request r;
  const char* error = parse(line, r);
  if (error) {
    out.word("-");
    out.word("ERR");
    out.word(error);
    return;
  }
  last_frame_ms_ = now_ms;  // every well-framed request is a heartbeat
  out.word(r.seq);
  dispatch(r, out);  // writes "OK ..." or "ERR <code> ..."
}

static bool nargs(const Request& r, uint8_t n, Writer& out) {
  if (r.nargs == n) return true;
  out.word("ERR");
  out.word("ARGS");
  out.word("count");
  return false;
}

static bool index(const Request& r, uint8_t n, uint8_t& i, Writer& out) {
  if (!parseIndex(r.args[0], i)) {
    out.word("ERR");
    out.word("ARGS");
    out.word("index");
    return false;
  }
  if (i >= n) {
    out.word("ERR");
    out.word("INDEX");
    out.integer(i);
    return false;
  }
  return true;
}

bool Controller::dispatch(const Request& r, Writer& out) {
  const char* v = r.verb;
  if (!strcmp(v, "HELLO")) {
    if (!nargs(r, 0, out)) return false;
    out.word("OK");
    out.word("PAROLAB");
    out.integer(kProtocolVersion);
    out.word(robot_);
    out.integer(n_);
    return true;
  }
  if (!strcmp(v, "PING")) {
    if (!nargs(r, 0, out)) return false;
    out.word("OK");
    return true;
  }
  if (!strcmp(v, "LIM")) {
    uint8_t i;
    if (!nargs(r, 1, out) || !index(r, n_, i, out)) return false;
    out.word("OK");
    out.integer(i);
    out.word(config_[i].name);
    out.number(config_[i].lo, 6);
    out.number(config_[i].hi, 6);
    out.number(config_[i].vmax, 6);
    return true;
  }
  if (!strcmp(v, "STATE")) {
    if (!nargs(r, 0, out)) return false;
    out.word("OK");
    out.integer(armed_ ? 1 : 0);
    writeFault(out);
    for (uint8_t i = 0; i < n_; ++i) out.number(q_[i]);
    for (uint8_t i = 0; i < n_; ++i) out.number(target_[i]);
    return true;
  }
  if (!strcmp(v, "STOP")) {
    if (!nargs(r, 0, out)) return false;
    stop(FAULT_STOP, 0);
    out.word("OK");
    return true;
  }
  if (!strcmp(v, "ARM")) {
    if (!nargs(r, 0, out)) return false;
    for (uint8_t i = 0; i < n_; ++i) {
      target_[i] = setpoint_[i] = q_[i];
      integral_[i] = last_error_[i] = 0;
    }
    armed_ = true;
    fault_ = FAULT_NONE;
    out.word("OK");
    return true;
  }
  if (!strcmp(v, "TGT")) {
    if (!nargs(r, n_, out)) return false;
    float values[kMaxJoints];
    for (uint8_t i = 0; i < n_; ++i) {
      if (!parseFloat(r.args[i], values[i])) {
        out.word("ERR");
        out.word("ARGS");
        out.word("number");
        return false;
      }
    }
    for (uint8_t i = 0; i < n_; ++i) {
      if (values[i] < config_[i].lo || values[i] > config_[i].hi) {
        out.word("ERR");
        out.word("LIMIT");
        out.integer(i);
        return false;
      }
    }
    if (!armed_) {
      out.word("ERR");
      out.word("STOPPED");
      writeFault(out);
      return false;
    }
    for (uint8_t i = 0; i < n_; ++i) target_[i] = values[i];
    out.word("OK");
    return true;
  }
  if (!strcmp(v, "PID")) {
    if (r.nargs != 1 && r.nargs != 4) return nargs(r, 4, out);
    uint8_t i;
    if (!index(r, n_, i, out)) return false;
    if (r.nargs == 4) {
      float g[3];
      for (uint8_t k = 0; k < 3; ++k) {
        if (!parseFloat(r.args[k + 1], g[k])) {
          out.word("ERR");
          out.word("ARGS");
          out.word("number");
          return false;
        }
        if (g[k] < 0) {
          out.word("ERR");
          out.word("ARGS");
          out.word("negative");
          return false;
        }
      }
      // NaN fails every comparison, so the test is "not <="
      if (!(g[0] <= bounds_.kp && g[1] <= bounds_.ki && g[2] <= bounds_.kd)) {
        out.word("ERR");
        out.word("ARGS");
        out.word("bounds");
        return false;
      }
      kp_[i] = g[0];
      ki_[i] = g[1];
      kd_[i] = g[2];
      integral_[i] = 0;
    }
    out.word("OK");
    out.integer(i);
    out.number(kp_[i]);
    out.number(ki_[i]);
    out.number(kd_[i]);
    return true;
  }
  out.word("ERR");
  out.word("VERB");
  return false;
}

void Controller::tick(uint32_t now_ms, float dt, const float* measured, float* duty) {
  for (uint8_t i = 0; i < n_; ++i) q_[i] = measured[i];
  if (armed_ && (uint32_t)(now_ms - last_frame_ms_) > kWatchdogMs) {
    watchdog_latency_ms_ = now_ms - last_frame_ms_;
    stop(FAULT_WATCHDOG, 0);
  }
  for (uint8_t i = 0; armed_ && i < n_; ++i) {
    float margin = kRangeMargin * (config_[i].hi - config_[i].lo);
    if (q_[i] < config_[i].lo - margin || q_[i] > config_[i].hi + margin) stop(FAULT_RANGE, i);
  }
  for (uint8_t i = 0; i < n_; ++i) {
    if (!armed_) {
      duty[i] = 0;
      continue;
    }
    float step = config_[i].vmax * dt;
    float d = target_[i] - setpoint_[i];
    setpoint_[i] += d > step ? step : (d < -step ? -step : d);
    float e = setpoint_[i] - q_[i];
    integral_[i] += e * dt;
    if (ki_[i] > 0) {  // anti-windup: the integral term alone never exceeds full duty
      float imax = 1.5f * config_[i].vmax / ki_[i];
      integral_[i] = integral_[i] > imax ? imax : (integral_[i] < -imax ? -imax : integral_[i]);
    }
    float u = kp_[i] * e + ki_[i] * integral_[i] + kd_[i] * (e - last_error_[i]) / dt;
    last_error_[i] = e;
    float dmax = 1.0f;
    float du = u * kDutyPerVmax / config_[i].vmax;
    duty[i] = du > dmax ? dmax : (du < -dmax ? -dmax : du);
  }
}

}  // namespace parolab
