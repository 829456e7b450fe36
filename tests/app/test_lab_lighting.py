"""The lab's lighting setting (app/lab/lighting.py): what each choice sends a tab."""

from __future__ import annotations

import typing

import pytest
from _viser_client import RawTab
from conftest import free_port, wait_for
from pydantic import ValidationError

from app.__main__ import build_settings, parse_args
from app.lab.lighting import HEMISPHERE_INTENSITY, LIGHTINGS, configure_lighting
from app.lab.server import LabServer
from app.settings import Settings


def _lighting_seen(lighting: str) -> list[dict]:
    settings = Settings.model_validate({"lab_lighting": lighting})
    lab = LabServer("127.0.0.1", free_port(), settings=settings, kind="5r")
    tab = RawTab(lab.port)
    try:
        assert wait_for(lambda: len(lab.sessions) == 1, 60)
        # the tab's first message batch holds the scene the server had set up before it came
        assert wait_for(lambda: "Robot" in tab.dropdowns, 60)
        return list(tab.lighting)
    finally:
        tab.close()
        lab.stop()


def test_lights_replace_the_hdri_with_a_hemisphere():
    seen = _lighting_seen("lights")
    env = [m for m in seen if m["type"] == "EnvironmentMapMessage"]
    assert len(env) == 1 and env[0]["hdri_data"] is None  # the built-in HDRI is switched off
    (hemi,) = [m for m in seen if m["type"] == "HemisphereLightMessage"]
    assert hemi["props"]["intensity"] == pytest.approx(HEMISPHERE_INTENSITY)


def test_environment_lighting_leaves_viser_default():
    # nothing sent: the client then shows its built-in HDRI and its two default lights
    assert _lighting_seen("environment") == []


def test_the_choices_agree_and_bad_ones_are_refused():
    assert typing.get_args(Settings.model_fields["lab_lighting"].annotation) == LIGHTINGS
    assert Settings().lab_lighting in LIGHTINGS
    assert build_settings(parse_args(["--lighting", "lights"])).lab_lighting == "lights"
    assert build_settings(parse_args([])).lab_lighting == Settings().lab_lighting
    with pytest.raises(SystemExit):
        parse_args(["--lighting", "dark"])
    with pytest.raises(ValidationError, match="lab_lighting"):
        Settings.model_validate({"lab_lighting": "dark"})
    with pytest.raises(ValueError, match="lab_lighting: 'dark'"):
        configure_lighting(None, "dark")
