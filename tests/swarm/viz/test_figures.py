"""Every figure of every shipped scenario has a title, axis labels with units, a legend where an
axes shows more than one series, colours that do not repeat and a legend that names only what is
drawn (figure_rules.py), checked on matplotlib's artists after a short run; and the checker
itself flags each kind of fault."""

from __future__ import annotations

import numpy as np
import pytest

from swarm import config
from swarm.registry import scenario_files
from swarm.runtime.runlog import RunLog
from swarm.runtime.tick import Simulation
from swarm.viz import plots

from figure_rules import problems
from swarm_factories import by_weight

# a few ticks each: enough for every series to have two points; the rendering scenarios are slow
STEPS = {"data_association_images": 3, "mission": 25, "stereo_follow_circle": 4, "stereo_follow_sine": 4}


@pytest.mark.parametrize("name", by_weight(sorted(scenario_files())))
def test_every_figure_of_a_shipped_scenario_follows_the_rules(tmp_path, name):
    sc = config.load(name, [f"sim.steps={STEPS.get(name, 8)}"])
    sim = Simulation(sc, observers=[RunLog(tmp_path / "run", 1, 50)])
    sim.run()
    with plots.keeping(write=False) as kept:
        paths = plots.plot_run(tmp_path / "run", tmp_path / "plots")
    assert [p for p, _ in kept] == paths and {"paths.png", "metrics.png", "info.png"} <= {p.name for p in paths}
    found = [line for p, fig in kept for line in problems(fig, p.name)]
    assert not found, "\n".join(found)


def _fig(n_axes: int = 1, **kw):
    plt = plots.pyplot()
    fig, axes = plt.subplots(n_axes, 1, squeeze=False, **kw)
    return fig, axes[:, 0]


def test_a_figure_that_follows_the_rules_passes():
    fig, (a, b) = _fig(2, sharex=True)
    t = np.arange(10.0)
    a.plot(t, t, color="C0", label="robot_0")
    a.plot(t, 2 * t, "--", color="C0")                # robot_0's desired value: its colour, no label of its own
    a.plot(t, -t, color="C1", label="robot_1")
    a.axhline(1.0, color="k", label="bound")          # a reference line
    a.legend()
    a.set_ylabel("e [px]")
    b.step(t, t % 3, color="C2")
    b.set_yticks([0, 1, 2], ["start", "bounded", "hold"])
    b.set_ylabel("mode")                               # named ticks: no unit needed
    b.set_xlabel("t [s]")                              # serves the axes above (shared x)
    sc = a.scatter(t, t, c=t)
    fig.colorbar(sc, ax=a, label="|d| [deg]")
    fig.suptitle("a good figure")
    try:
        assert problems(fig) == []
    finally:
        plots.pyplot().close(fig)


def test_each_rule_flags_its_fault():
    plt = plots.pyplot()
    t = np.arange(10.0)
    cases = []
    fig, (a,) = _fig()                                 # no title; labels without units, the same on both axes
    a.plot(t, t)
    a.set_xlabel("arctan(e)")
    a.set_ylabel("arctan(e)")
    cases.append((fig, ["title:", "x label 'arctan(e)' has no unit", "x and y read the same"]))
    fig, (a,) = _fig()                                 # the old epipole plot: the labels differ only in subscripts
    a.plot(t, t)
    a.set(title="epipoles", xlabel="arctan(e_ij / 500 px) [deg]", ylabel="arctan(e_ji / 500 px) [deg]")
    cases.append((fig, ["x and y read the same but for subscripts"]))
    fig, (a,) = _fig()                                 # 12 robots in tab10's 10 colours, no legend
    for j in range(12):
        a.plot(t, t + j)
    a.set(title="paths", xlabel="x [m]", ylabel="y [m]")
    cases.append((fig, ["legend: 10 series and none of colour", "colours: 12 unnamed lines in 10 colours"]))
    fig, (a,) = _fig()                                 # the same, with a legend: the colours still repeat
    for j in range(12):
        a.plot(t, t + j, label=f"robot_{j}")
    a.legend()
    a.set(title="paths", xlabel="x [m]", ylabel="y [m]")
    cases.append((fig, ["colours: (0.122, 0.467, 0.706) is used for 2 different series: ['robot_0', 'robot_10']"]))
    fig, (a,) = _fig()                                 # a title that promises goals that are not drawn
    a.plot(t, t, color="C0")
    a.plot(t[:1], t[:1], "o", color="C0")
    a.set(title="paths (o start, x goal)", xlabel="x [m]", ylabel="y [m]")
    cases.append((fig, ["title: names 'x' for 'goal', and none is drawn"]))
    fig, (a,) = _fig()                                 # a legend entry for a track of zero length
    a.plot(t, t, color="C0", label="robot_0")
    a.plot([0.5, 0.5], [0.5, 0.5], ":", color="0.4", label="camera (ground track)")
    a.legend()
    a.set(title="top view", xlabel="x [m]", ylabel="y [m]")
    cases.append((fig, ["visible: legend entry 'camera (ground track)' names nothing drawn"]))
    fig, (a, b) = _fig(2)                              # two panels, two meanings, one colour
    a.plot(t, t, color="C0")
    a.set(title="rho", xlabel="t [s]", ylabel="rho [1/m]")
    b.plot(t, t, color="C0")
    b.set(xlabel="t [s]", ylabel="b [m]")
    cases.append((fig, ["colours: (0.122, 0.467, 0.706) is used for 2 different series: ['<b [m]>', '<rho [1/m]>']"]))
    try:
        for fig, wanted in cases:
            found = problems(fig)
            for w in wanted:
                assert any(w in line for line in found), (w, found)
    finally:
        for fig, _ in cases:
            plt.close(fig)


def test_info_units_of_layers_and_of_undeclared_keys():
    from swarm.viz.info_units import info_unit

    assert info_unit("w", ["heading_consensus"]) == "rad/s"
    assert info_unit("epipole_consensus.w_i", ["t_viz_align_then_halt"]) == "rad/s"  # a layer's key: the layer's unit
    assert info_unit("phase", ["t_viz_align_then_halt"]) == "-"                      # the composite's own
    assert info_unit("phase", ["servo_epipolar"]) == "-"
    assert info_unit("v", ["stereo_leader", "stereo_follower"]) == "m/s"
    assert info_unit("x_d", ["servo_fov_5step", "pbvs"]) == "d"
    assert info_unit("V", ["ibvs", "pbvs"]) == "- | m^2 + rad^2"                      # two behaviours disagree: both shown
    assert info_unit("brand_new", ["heading_consensus"]) == "?"
    from figure_rules import UNIT

    assert not UNIT.search("brand_new [?]") and UNIT.search("w [rad/s]") and UNIT.search("n [-]")
