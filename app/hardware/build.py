"""Build the firmware for a registered robot: for the Arduino Mega 2560 (avr-gcc + Debian's
Arduino core, via ``firmware/Makefile``) or as the host simulator (g++, ``firmware/host``).

    python -m app.hardware.build --robot hyrecro --out /tmp/fw          # AVR .elf/.hex
    python -m app.hardware.build --robot hyrecro --out /tmp/fw --host   # ./parolab-sim

``build_simavr_runner`` compiles ``firmware/simavr/run.c``, which runs the AVR build in simavr
with its UART on a pseudo-terminal. Both firmware builds stage a copy of ``firmware/parolab``
with ``robot_config.h`` generated from ``robots/`` (``app.hardware.profile``), so the limits
compiled in are the registry's.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from app.hardware.profile import render_header

FIRMWARE = Path(__file__).resolve().parent / "firmware"
SKETCH = FIRMWARE / "parolab"
ARDUINO_CORE = Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino")
FLASH_BYTES = 256 * 1024 - 8 * 1024  #: ATmega2560 flash minus the 8 KB bootloader
RAM_BYTES = 8 * 1024


class BuildError(RuntimeError):
    pass


@dataclass(frozen=True)
class AvrBuild:
    elf: Path
    hex: Path
    flash: int  #: bytes of program memory (.text + .data)
    ram: int  #: bytes of static RAM (.data + .bss + .noinit)


def missing_avr_tools() -> str | None:
    """Why the AVR build cannot run here, or None."""
    for tool in ("avr-gcc", "avr-g++", "avr-objcopy", "avr-size", "make"):
        if shutil.which(tool) is None:
            return f"{tool} not installed (Debian: gcc-avr avr-libc arduino-core-avr)"
    if not (ARDUINO_CORE / "Arduino.h").exists():
        return f"Arduino core not found at {ARDUINO_CORE} (Debian: arduino-core-avr)"
    return None


def stage(kind: str, out: Path) -> Path:
    """Copy the sketch to ``out/parolab`` with the generated ``robot_config.h``."""
    dst = out / "parolab"
    dst.mkdir(parents=True, exist_ok=True)
    for f in SKETCH.iterdir():
        if f.is_file() and f.name != "robot_config.h":
            shutil.copy2(f, dst / f.name)
    (dst / "robot_config.h").write_text(render_header(kind))
    return dst


def _run(cmd: list[str], cwd: Path | None = None) -> str:
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300)
    if p.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n{p.stdout[-4000:]}\n{p.stderr[-4000:]}")
    return p.stdout


def build_avr(kind: str, out: Path, jobs: int = 2) -> AvrBuild:
    why = missing_avr_tools()
    if why:
        raise BuildError(why)
    sketch = stage(kind, out)
    build = out / "build"
    text = _run(["make", "-s", f"-j{jobs}", "-C", str(FIRMWARE), f"SKETCH={sketch}", f"BUILD={build}"])
    flash = re.search(r"Program:\s+(\d+) bytes", text)
    ram = re.search(r"Data:\s+(\d+) bytes", text)
    if not flash or not ram:
        raise BuildError(f"avr-size output not understood:\n{text}")
    return AvrBuild(build / "parolab.elf", build / "parolab.hex", int(flash[1]), int(ram[1]))


def build_host_sim(kind: str, out: Path) -> Path:
    cxx = shutil.which("g++") or shutil.which("c++")
    if cxx is None:
        raise BuildError("no host C++ compiler (g++)")
    sketch = stage(kind, out)
    exe = out / "parolab-sim"
    _run(
        [
            cxx,
            "-std=c++11",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            f"-I{sketch}",
            str(FIRMWARE / "host" / "sim.cpp"),
            str(sketch / "controller.cpp"),
            str(sketch / "protocol.cpp"),
            "-o",
            str(exe),
            "-lm",
        ]
    )
    return exe


SIMAVR_INCLUDE = Path("/usr/include/simavr")


def missing_simavr() -> str | None:
    """Why the firmware cannot run in simavr here, or None."""
    if not (SIMAVR_INCLUDE / "parts" / "uart_pty.h").exists():
        return "simavr headers not installed (Debian: libsimavr-dev libsimavrparts1)"
    if shutil.which("cc") is None:
        return "no host C compiler"
    return None


def build_simavr_runner(out: Path) -> Path:
    """``parolab-simavr``: simavr with UART0 on a pty, paced to real time (firmware/simavr)."""
    why = missing_simavr()
    if why:
        raise BuildError(why)
    out.mkdir(parents=True, exist_ok=True)
    exe = out / "parolab-simavr"
    src = FIRMWARE / "simavr" / "run.c"
    _run(
        [
            "cc",
            "-O2",
            "-Wall",
            f"-I{SIMAVR_INCLUDE}",
            str(src),
            "-o",
            str(exe),
            "-lsimavr",
            "-lsimavrparts",
            "-lpthread",
        ]
    )
    return exe


def pot_millivolts(kind: str) -> list[int]:
    """ADC inputs (mV at 5 V) that put each potentiometer joint at its home position."""
    from app.hardware.profile import profile

    return [round(5000 * (j.home - j.lo) / (j.hi - j.lo)) for j in profile(kind) if j.sensor == "pot"]


def main(argv: list[str] | None = None) -> None:
    import robots

    ap = argparse.ArgumentParser(prog="python -m app.hardware.build", description=__doc__)
    ap.add_argument("--robot", required=True, choices=sorted(robots.REGISTRY))
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--host", action="store_true", help="build the host simulator instead")
    a = ap.parse_args(argv)
    try:
        if a.host:
            print(build_host_sim(a.robot, a.out))
        else:
            b = build_avr(a.robot, a.out)
            print(f"{b.hex}: flash {b.flash} B of {FLASH_BYTES}, RAM {b.ram} B of {RAM_BYTES}")
    except BuildError as exc:
        raise SystemExit(str(exc)) from None


if __name__ == "__main__":
    main()
