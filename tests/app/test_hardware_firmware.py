"""The Arduino Mega 2560 firmware compiles with avr-gcc for every registered robot,
fits the board, and the committed ``robot_config.h`` is the one ``robots/`` generates."""

from __future__ import annotations

import re

import pytest

import robots
from app.hardware import build
from app.hardware.profile import REAL_ROBOTS, hardware_preset, render_header

AVR_MISSING = build.missing_avr_tools()


@pytest.fixture(scope="session")
def core_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("arduino-core")


@pytest.mark.skipif(AVR_MISSING is not None, reason=str(AVR_MISSING))
@pytest.mark.parametrize(
    "kind", [k for k in REAL_ROBOTS if k in robots.REGISTRY] or sorted(robots.REGISTRY)[:1]
)
def test_firmware_compiles_for_the_mega(kind, tmp_path, core_dir, monkeypatch):
    monkeypatch.setenv("CORE_BUILD", str(core_dir))  # the Arduino core is built once
    b = build.build_avr(kind, tmp_path)
    assert b.elf.stat().st_size > 0
    hex_lines = b.hex.read_text().split()
    assert hex_lines[-1] == ":00000001FF"  # Intel HEX end record
    assert 4000 < b.flash < build.FLASH_BYTES
    assert b.ram < build.RAM_BYTES // 2, "leave half the RAM for the stack"
    # the limits compiled in are the registry's
    config = (tmp_path / "parolab" / "robot_config.h").read_text()
    r = robots.get(kind)
    for s in r.joint_specs(r.presets[hardware_preset(kind)]):
        row = re.search(rf'\{{"{re.escape(s.name)}", ([^,]+)f, ([^,]+)f,', config)
        assert row, s.name
        assert float(row[1]) == pytest.approx(s.min, rel=1e-7)
        assert float(row[2]) == pytest.approx(s.max, rel=1e-7)
    print(f"{kind}: flash {b.flash} B, RAM {b.ram} B")


def test_committed_robot_config_is_current():
    committed = (build.SKETCH / "robot_config.h").read_text()
    kind = re.search(r'#define PAROLAB_ROBOT "([^"]+)"', committed)[1]
    preset = re.search(r'#define PAROLAB_PRESET "([^"]+)"', committed)[1]
    assert kind in robots.REGISTRY
    assert committed == render_header(kind, preset), "regenerate with python -m app.hardware.profile"


def test_too_many_joints_is_refused(monkeypatch):
    from app.hardware import profile

    monkeypatch.setattr(profile, "MAX_JOINTS", 1)
    with pytest.raises(ValueError, match="joints"):
        profile.render_header(next(iter(robots.REGISTRY)))
