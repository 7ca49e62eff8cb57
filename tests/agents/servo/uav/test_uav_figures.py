"""The UAV metric and the seed-001 figures: the figures' reference lines are the scenario's true
values (rho = 1/d*, b = d* of goal.reference over the target) and the desired path is xi_d(t)."""

import numpy as np
import pytest

from swarm.cli import main
from swarm.runtime.runlog import load_run
from swarm.viz.figures.uav import estimates_figure, path_figure, references
from swarm.viz.plots import pyplot

SCENARIO = "uav_adaptive_tracking"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The shipped scenario, and one whose F* is 2.5 m above the target and whose circle (r = 0.6,
    at z = 4) does not start at F*'s height: b = 2.5, rho = 0.4 (read from goal.path[0], the old
    figure said b = 4)."""
    root = tmp_path_factory.mktemp("uav")
    path = [[float(0.6 * np.cos(a)), float(0.6 * np.sin(a) + 0.2), 4.0, 0.0] for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)]
    sets = {"shipped": [], "moved": ["agents[0].goal.reference=[0.0, 0.0, 2.5, 0.0]",
                                     "agents[0].goal.path=" + str([[round(v, 6) for v in p] for p in path])]}
    out = {}
    for name, extra in sets.items():
        folder = root / name
        args = ["run", SCENARIO, "--quiet", "--out", str(folder), "--set", "sim.steps=100", "--set", "sim.dt=0.02"]
        for s in extra:
            args += ["--set", s]
        assert main(args) == 0
        out[name] = load_run(folder)
    return out


def test_tracking_metric_is_the_distance_to_the_circle(runs):
    r = runs["shipped"]
    x = r.states("uav")[:, 0, :3]
    w = 2 * np.pi / 10.0
    want = np.linalg.norm(x[1:] - np.stack([np.cos(w * r["t"][1:]), np.sin(w * r["t"][1:]), np.full(len(x) - 1, 5.0)], -1), axis=1)
    assert np.allclose(r["metric_uav_tracking_error"][1:], want, atol=1e-6)


@pytest.mark.parametrize("name,b,centre,radius", [("shipped", 3.0, (0.0, 0.0, 5.0), 1.0), ("moved", 2.5, (0.0, 0.2, 4.0), 0.6)])
def test_figure_reference_lines_are_the_scenarios_true_values(runs, name, b, centre, radius):
    run = runs[name]
    ((meta, ref, points),) = references(run)
    assert ref.b == pytest.approx(b) and ref.rho == pytest.approx(1 / b)
    plt = pyplot()
    cols = [meta["offset"]]
    fig = estimates_figure(plt, run["t"], run["info_rho_hat"][:, cols], run["info_b_hat"][:, cols], ref)
    (rho_ax, b_ax) = fig.axes
    assert [ln.get_ydata()[0] for ln in rho_ax.lines[1:]] == pytest.approx([1 / b])
    assert [ln.get_ydata()[0] for ln in b_ax.lines[1:]] == pytest.approx([b])
    assert f"true b = {b:.4g} m" in [t.get_text() for t in b_ax.get_legend().get_texts()]
    plt.close(fig)
    fig = path_figure(plt, run.states(meta["name"]), meta, ref, points)
    (desired,) = [ln for ln in fig.axes[0].lines if ln.get_label() == "desired path"]
    x, y, z = desired.get_data_3d()
    assert np.allclose(np.hypot(x - centre[0], y - centre[1]), radius, atol=1e-6) and np.allclose(z, centre[2])
    plt.close(fig)


@pytest.mark.slow
def test_swarm_plot_draws_the_three_paper_figures(runs):
    out = runs["shipped"].folder
    assert main(["plot", str(out)]) == 0
    for name in ("uav_path3d_uav.png", "uav_image_uav.png", "uav_estimates_uav.png"):
        assert (out / "plots" / name).stat().st_size > 10_000
