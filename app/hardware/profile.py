"""Actuator profiles of the real robots and the firmware's generated ``robot_config.h``.

Joint names and limits come from ``robots/`` (the preset the real robot is built to, e.g.
HyReCRo's ``prototype-8.1``), so the firmware, the
emulator and the server can never disagree about them (the driver also checks at connect).
What ``robots/`` does not know -- velocity limits, sensors, wiring -- is decided here from the
joint's unit, after the HyReCRo prototype (thesis 8.1):

- lengths (m, cm, mm): Actuonix L12-50-210-12-P linear actuator, potentiometer feedback read
  by the ADC over the whole stroke (0-5 V = joint min-max); no-load speed about 5 mm/s at
  12 V, so ``vmax`` = 4 mm/s in the joint's unit.
- angles (rad): Maxon A-max 22 DC motor with a 590:1 gearbox (about 1.5 rad/s at the output)
  and a quadrature encoder; ``vmax`` = 1 rad/s. Encoders are relative: the robot must be
  powered up in its home posture (``Robot.home``), which is where the count starts.
- anything else ("u"): potentiometer, full range in 4 s.

    python -m app.hardware.profile --robot hyrecro > app/hardware/firmware/parolab/robot_config.h
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from typing import Literal

import robots

#: metres per unit of length
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
L12_VMAX_M_S = 0.004
MOTOR_VMAX_RAD_S = 1.0
#: Maxon encoder counts per motor turn (x2 decoding of a 16 CPT channel pair) times the gear
ENCODER_COUNTS_PER_RAD = 2 * 16 * 590 / (2 * math.pi)
#: Arduino Mega 2560 pins: PWM outputs (not 2/3, which carry encoder interrupts), external
#: interrupt pins for encoder channel A, analog inputs for potentiometers
PWM_PINS = (4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 44, 45, 46)
INTERRUPT_PINS = (2, 3, 18, 19, 20, 21)
MAX_JOINTS = 12  #: parolab::kMaxJoints
#: protective bounds on the PID gains of every joint, (min, max): kp in 1/s, ki in 1/s^2, kd
#: in s. The firmware's loop runs at 500 Hz (dt = 2 ms) on actuators with a ~20 ms time
#: constant: kp above ~1/tau = 50/s already oscillates, kd/dt multiplies sensor noise. The
#: bounds leave five times the shipped gains (kp 20) for tuning and refuse the rest.
GAIN_BOUNDS = {"kp": (0.0, 100.0), "ki": (0.0, 500.0), "kd": (0.0, 0.05)}


@dataclass(frozen=True)
class JointHardware:
    name: str
    lo: float
    hi: float
    unit: str
    vmax: float  #: units/s
    sensor: Literal["pot", "encoder"]
    home: float
    kp: float = 20.0  #: PID output in units/s per unit of error (as the emulator)
    ki: float = 0.0
    kd: float = 0.0


#: the real robots of PaRoLa (thesis 4.3.2 remote 5R, 8.1 HyReCRo prototype); the firmware is
#: compiled for these in CI (any registered robot can be built and emulated)
REAL_ROBOTS = ("hyrecro", "5r")
#: the preset each real robot is built to (thesis 8.1 for HyReCRo); others use the default
HARDWARE_PRESETS = {"hyrecro": "prototype-8.1"}


def check_gains(kp: float, ki: float, kd: float) -> tuple[float, float, float]:
    """The gains as floats, each finite and inside :data:`GAIN_BOUNDS`; FieldError naming
    the first one outside."""
    from kinematics import FieldError

    out = []
    for name, value in zip(("kp", "ki", "kd"), (kp, ki, kd), strict=True):
        lo, hi = GAIN_BOUNDS[name]
        v = float(value)
        if not (math.isfinite(v) and lo <= v <= hi):
            raise FieldError(name, f"{value} outside the protective bounds [{lo}, {hi}]")
        out.append(v)
    return out[0], out[1], out[2]


def hardware_preset(kind: str, preset: str | None = None) -> str:
    """The preset name of the real robot ``kind`` (``preset`` if given; KeyError if unknown)."""
    r = robots.get(kind)
    name = preset or HARDWARE_PRESETS.get(kind) or next(iter(r.presets))
    if name not in r.presets:
        raise KeyError(f"{kind} has no preset {name!r}; has {sorted(r.presets)}")
    return name


def profile(kind: str, preset: str | None = None) -> tuple[JointHardware, ...]:
    """The actuators of robot ``kind`` built to ``preset`` (default :func:`hardware_preset`)."""
    r = robots.get(kind)
    g = r.presets[hardware_preset(kind, preset)]
    out = []
    for s, h in zip(r.joint_specs(g), r.home(g), strict=True):
        span = s.max - s.min
        if s.unit in LENGTH_UNITS:
            vmax, sensor = L12_VMAX_M_S / LENGTH_UNITS[s.unit], "pot"
        elif s.unit == "rad":
            vmax, sensor = MOTOR_VMAX_RAD_S, "encoder"
        else:
            vmax, sensor = span / 4.0, "pot"
        home = float(min(max(float(h), s.min), s.max))
        out.append(JointHardware(s.name, s.min, s.max, s.unit, vmax, sensor, home))
    return tuple(out)


def cf(x: float) -> str:
    """A C float literal (``2`` -> ``2.0f``)."""
    text = f"{float(x):.9g}"
    if not any(c in text for c in ".en"):
        text += ".0"
    return text + "f"


def render_header(kind: str, preset: str | None = None) -> str:
    """``robot_config.h`` for the firmware: joint table and wiring (ValueError if the robot
    needs more pins than the Mega has)."""
    preset = hardware_preset(kind, preset)
    joints = profile(kind, preset)
    if len(joints) > MAX_JOINTS:
        raise ValueError(f"{kind}: {len(joints)} joints, the firmware handles {MAX_JOINTS}")
    pots = [j for j in joints if j.sensor == "pot"]
    encs = [j for j in joints if j.sensor == "encoder"]
    if len(pots) > 16 or len(encs) > len(INTERRUPT_PINS):
        raise ValueError(f"{kind}: too many sensors for an Arduino Mega 2560")
    rows, wiring = [], []
    n_pot = n_enc = 0
    for i, j in enumerate(joints):
        rows.append(
            f'    {{"{j.name}", {cf(j.lo)}, {cf(j.hi)}, {cf(j.vmax)}, {cf(j.kp)}, {cf(j.ki)}, '
            f"{cf(j.kd)}}},  // {j.unit}"
        )
        if j.sensor == "pot":
            wiring.append(f"    {{SENSOR_POT, A{n_pot}, 0, {PWM_PINS[i]}, {30 + i}, 0.0f, 1023.0f}},")
            n_pot += 1
        else:
            wiring.append(
                f"    {{SENSOR_ENCODER, {INTERRUPT_PINS[n_enc]}, {22 + n_enc}, {PWM_PINS[i]}, {30 + i}, "
                f"{cf(ENCODER_COUNTS_PER_RAD)}, 0.0f}},"
            )
            n_enc += 1
    return "\n".join(
        [
            f"// Generated by `python -m app.hardware.profile --robot {kind} --preset {preset}`",
            "// from robots/ and app/hardware/profile.py. Do not edit: regenerate (a test checks",
            "// that this file is current).",
            "#pragma once",
            "",
            f'#define PAROLAB_ROBOT "{kind}"',
            f'#define PAROLAB_PRESET "{preset}"',
            f"#define PAROLAB_JOINTS {len(joints)}",
            f"#define PAROLAB_ENCODERS {len(encs)}",
            "",
            "// upper bounds on the PID gains (GAIN_BOUNDS): the board refuses gains above them",
            "static const parolab::GainBounds kGainBounds = {"
            + ", ".join(cf(GAIN_BOUNDS[name][1]) for name in ("kp", "ki", "kd"))
            + "};",
            "",
            "// name, min, max, vmax, kp, ki, kd",
            "static const parolab::JointConfig kJoints[PAROLAB_JOINTS] = {",
            *rows,
            "};",
            "",
            "// power-up posture (encoders count from here), robots/ Robot.home",
            "static const float kHome[PAROLAB_JOINTS] = {"
            + ", ".join(f"{cf(j.home)}" for j in joints)
            + "};",
            "",
            "#ifdef PAROLAB_BOARD",
            "// sensor, pin (analog input or encoder A interrupt pin), encoder B pin, PWM pin, DIR pin,",
            "// counts per unit (encoder) or ADC reading at min (pot), ADC reading at max (pot)",
            "static const Wiring kWiring[PAROLAB_JOINTS] = {",
            *wiring,
            "};",
            "#endif",
            "",
        ]
    )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m app.hardware.profile", description=__doc__)
    ap.add_argument("--robot", required=True, choices=sorted(robots.REGISTRY))
    ap.add_argument("--preset", help="geometry preset the robot is built to (default: per robot)")
    a = ap.parse_args(argv)
    try:
        print(render_header(a.robot, a.preset), end="")
    except KeyError as exc:
        ap.error(str(exc))


if __name__ == "__main__":
    main()
