"""The scenario's typed ``view:`` block (swarm/view_options.py): validated with the scenario,
errors name the field, and the schema does not import the viewer."""

from __future__ import annotations

import subprocess
import sys

import pytest

from swarm import config
from swarm.view_options import LAYERS, ViewOptions, robot_size
from swarm.viz.live import view_options

from viz_support import viz_raw


def load(view: dict) -> config.Scenario:
    raw = viz_raw()
    raw["view"] = view
    return config.validate(raw)


def test_view_options_are_typed_in_the_scenario_and_errors_name_the_field():
    sc = load({"speed": 2, "hide": ["trails", "frustums"]})
    assert isinstance(sc.view, ViewOptions) and sc.view.speed == 2 and sc.view.hide == ["trails", "frustums"]
    assert config.validate(config.to_builtins(sc)).view == sc.view  # the resolved config validates again
    for view, match in (({"speed": -1}, r"^view\.speed: "), ({"sped": 1}, r"^view\.sped: unknown key.*did you mean 'speed'"),
                        ({"fps": 60}, r"^view\.fps: "), ({"hide": ["trail"]}, r"^view: .*no layer 'trail'; did you mean 'trails'"),
                        ({"select": "robot_5"}, r"^view\.select: no agent 'robot_5'; agents are robot_0 \.\. robot_4")):
        with pytest.raises(config.ConfigError, match=match):
            load(view)
    assert set(LAYERS) >= {"graph", "frustums", "trails", "features", "names"}


def test_overrides_are_validated_and_robot_size_follows_the_scene():
    sc = load({})
    assert view_options(sc.view, {"speed": 0}).speed == 0
    with pytest.raises(config.ConfigError, match=r"^view\.trail: "):
        view_options(sc.view, {"trail": -3})
    assert robot_size(ViewOptions(), (-10, 10, -2, 2)) == pytest.approx(0.7)
    assert robot_size(ViewOptions(), (-1, 1, -1, 1)) == 0.2 and robot_size(ViewOptions(), (-50, 50, 0, 1)) == 1.0
    assert robot_size(ViewOptions(robot_size=0.33), (-50, 50, 0, 1)) == 0.33


def test_the_schema_does_not_import_the_viewer():
    code = "import sys, swarm.config; sys.exit(any(m.startswith('swarm.viz') for m in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
