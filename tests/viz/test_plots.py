"""Figures a reader can trust: energy axes without offsets, drawings with their scales."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

import robi
from robi.viz import plots


@pytest.fixture()
def captured(monkeypatch):
    figures = []

    def keep(fig, path, dpi=110, processes=1):
        figures.append(fig)

    monkeypatch.setattr(plots, "save_figure", keep)
    return figures


def _drawn(fig):
    FigureCanvasAgg(fig).draw()
    return fig


def _energy_axes(fig):
    return [a for a in fig.axes if "energy" in a.get_ylabel()]


def test_energy_axes_show_joules_not_an_offset(captured, tmp_path):
    robi_run = robi.simulate(robi.RobiModel(robi.load("thesis-2006")), 2.0, 40.0)
    whipple = robi.simulation.simulate(robi.model_of(robi.load("thesis-2006"), "whipple"), 2.0,
                                       4.5, lean0=0.01)
    plots.plot_run(robi_run, tmp_path / "r.png")
    plots.plot_whipple_run(whipple, tmp_path / "w.png")
    assert len(captured) == 2
    for fig in captured:
        axes = _energy_axes(_drawn(fig))
        assert axes
        for a in axes:  # before: "1e-8 + 1.2345e3" style offsets over round-off wiggles
            assert a.yaxis.get_major_formatter().get_offset() == ""


def test_the_side_view_has_its_x_scale(captured, tmp_path):
    plots.draw_bicycle(robi.load("robi-components"), tmp_path / "b.png")
    fig = _drawn(captured[0])
    side = next(a for a in fig.axes if a.get_title() == "side view")
    labels = [t for t in side.get_xticklabels() if t.get_visible() and t.get_text()]
    assert labels, "the side view's x tick labels are hidden"  # before: shared and hidden
    assert "forward" in side.get_xlabel()


def test_a_conserved_energy_is_drawn_flat_not_as_magnified_round_off(captured, tmp_path):
    whipple = robi.simulation.simulate(robi.model_of(robi.load("thesis-2006"), "whipple"), 2.0,
                                       4.5, lean0=0.01)
    energy = np.asarray(whipple["total_energy"])
    assert np.ptp(energy) < 1e-8 * abs(energy[0])  # conserved to round-off
    plots.plot_whipple_run(whipple, tmp_path / "w.png")
    (a,) = _energy_axes(_drawn(captured[0]))
    lo, hi = a.get_ylim()
    # before: the limits hugged the 1e-8 J wiggles, which then filled the panel as noise
    assert hi - lo >= 1e-6 * abs(energy[0]) and lo < energy.min() and energy.max() < hi


def _pixels(path):
    from matplotlib.image import imread

    return imread(path)


def _run_and_its_figure(kind: str):
    """A short run of the figure kind's model, and the function that draws its figure."""
    model = robi.load("thesis-2006")
    if kind == "chain":
        return robi.simulate(robi.RobiModel(model), 2.0, 40.0), plots.plot_run
    run = robi.simulation.simulate(robi.model_of(model, "whipple"), 2.0, 4.5, lean0=0.01)
    return run, plots.plot_whipple_run


@pytest.mark.parametrize("kind", ["chain", "rolling"])
@pytest.mark.slow
def test_a_warmed_up_figure_is_pixel_for_pixel_a_fresh_one(kind, tmp_path):
    run, draw = _run_and_its_figure(kind)
    draw(run, tmp_path / "fresh.png")
    plots.warm_up(kind)
    assert len(plots._WARM[kind]) == 1
    draw(run, tmp_path / "warm.png")
    assert plots._WARM[kind] == []  # taken by that figure, not by a later one
    np.testing.assert_array_equal(_pixels(tmp_path / "warm.png"), _pixels(tmp_path / "fresh.png"))
    plots.warm_up(kind, keep=1)
    plots.warm_up(kind, keep=1)  # a stock of one is not stacked higher
    assert len(plots._WARM[kind]) == 1
    plots._WARM[kind].clear()
    with pytest.raises(ValueError, match="allowed: chain, rolling"):
        plots.warm_up("eigenvalues")


@pytest.mark.parametrize("kind, ready", [("chain", 0), ("chain", 3), ("rolling", 4)])
@pytest.mark.slow
def test_a_warm_up_the_figure_interrupts_is_the_same_picture(kind, ready, tmp_path,
                                                             monkeypatch):
    # the figure's helper warms panel by panel until its run comes: it stops at once, and the
    # panels left cold are drawn with the figure, to the same pixels
    from matplotlib.figure import Figure

    run, draw = _run_and_its_figure(kind)
    draw(run, tmp_path / "fresh.png", processes=2)
    drawn, asked = [], []
    real = Figure.draw_artist
    monkeypatch.setattr(Figure, "draw_artist", lambda fig, a: (drawn.append(a), real(fig, a)))

    def wanted() -> bool:
        asked.append(len(drawn))
        return len(drawn) >= ready

    plots.warm_up(kind, wanted=wanted)
    fig, axes = plots._WARM[kind][-1]
    assert drawn == list(axes[:ready]) and asked == list(range(ready + 1))
    draw(run, tmp_path / "warm.png", processes=2)
    assert plots._WARM[kind] == []
    np.testing.assert_array_equal(_pixels(tmp_path / "warm.png"), _pixels(tmp_path / "fresh.png"))


def test_the_png_has_the_pixels_matplotlib_would_write(tmp_path):
    """save_figure encodes PNG itself (RGB, a quicker zlib level): the picture is unchanged."""
    import io

    from matplotlib.figure import Figure
    from matplotlib.image import imread

    def figure():
        fig = Figure(figsize=(4, 3))
        ax = fig.add_subplot()
        ax.plot([0, 1, 2], [0, 1, 4], label="a line")
        ax.legend()
        fig.suptitle("χ / rad")
        return fig

    plots.save_figure(figure(), tmp_path / "ours.png", dpi=110)
    buf = io.BytesIO()
    figure().savefig(buf, format="png", dpi=110)
    buf.seek(0)
    theirs = imread(buf)
    ours = imread(tmp_path / "ours.png")
    assert ours.shape == (330, 440, 3) and np.all(theirs[..., 3] == 1.0)
    np.testing.assert_array_equal(ours, theirs[..., :3])
    transparent = figure()
    transparent.patch.set_alpha(0.0)  # not opaque: the alpha channel is kept
    plots.save_figure(transparent, tmp_path / "clear.png", dpi=110)
    assert imread(tmp_path / "clear.png").shape == (330, 440, 4)


def test_png_encoding_round_trips_every_shape_and_refuses_others():
    """The hand-written PNG (Up filter, zlib) decodes, with Pillow, to the very pixels."""
    import io

    from PIL import Image

    rng = np.random.default_rng(7)
    for shape in [(1, 1, 3), (1, 5, 4), (7, 1, 3), (33, 17, 4), (64, 48, 3)]:
        pixels = rng.integers(0, 256, shape, dtype=np.uint8)
        if shape[0] > 2:
            pixels[1] = pixels[0]  # a repeated row (the filter's zeros) and wrap-around below
            pixels[2] = 255 - pixels[1]
        image = Image.open(io.BytesIO(plots._png(pixels)))
        assert image.mode == ("RGB" if shape[2] == 3 else "RGBA")
        np.testing.assert_array_equal(np.asarray(image), pixels)
    for bad in (np.zeros((4, 4, 3), np.float64), np.zeros((4, 4, 2), np.uint8)):
        with pytest.raises(ValueError, match="allowed: uint8"):
            plots._png(bad)


@pytest.mark.slow
def test_a_figure_drawn_in_two_processes_is_the_one_drawn_in_one(tmp_path):
    """The command line's helper draws half the panels in a forked process: the same bytes.

    In a fresh interpreter (this one may run threads, where nothing forks). The process
    asked for two draws only every second axes; a forked process that fails leaves
    everything drawn here, unchanged.
    """
    import json
    import os
    import subprocess
    import sys

    code = """
import json, os
import numpy as np
from matplotlib.axes import Axes
from matplotlib.image import imread
import robi
from robi.viz import plots

bike = robi.load("thesis-2006")
runs = {"runs": (plots.plot_run, robi.simulate(robi.RobiModel(bike), 2.0, 40.0)),
        "whipple": (plots.plot_whipple_run, robi.simulation.simulate(
            robi.model_of(bike, "whipple"), 2.0, 4.5, lean0=0.01))}
drawn, forks, real_fork = [], [], os.fork
original = Axes.draw
def draw(self, renderer):
    if self.get_visible():
        drawn.append(self.get_ylabel())
    return original(self, renderer)
Axes.draw = draw
def fork():
    pid = real_fork()
    forks.append(pid)
    return pid
os.fork = fork
out = {}
for kind, (plot, run) in runs.items():
    plot(run, kind + "1.png")
    everything = list(drawn)
    drawn.clear()
    plot(run, kind + "2.png", processes=2)
    out[kind] = {"same": bool(np.array_equal(imread(kind + "1.png"), imread(kind + "2.png"))),
                 "all": everything, "here": list(drawn), "forks": len(forks)}
    drawn.clear()
    forks.clear()
def failing():
    pid = real_fork()
    if pid == 0:
        os._exit(1)
    return pid
os.fork = failing
plots.plot_run(runs["runs"][1], "runs3.png", processes=2)
out["failed"] = {"same": bool(np.array_equal(imread("runs1.png"), imread("runs3.png"))),
                 "here": list(drawn)}
print(json.dumps(out))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=tmp_path, timeout=300, env={**os.environ, "ROBI_NO_FORK": ""})
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    two = (os.cpu_count() or 1) > 1
    for kind in ("runs", "whipple"):
        got = out[kind]
        assert got["same"], kind
        n = len(got["all"])
        assert n == (6 if kind == "runs" else 5)
        if two:  # only every second axes here (before: every axes, and no fork)
            assert got["forks"] == 1 and got["here"] == got["all"][::2], got
        else:
            assert got["forks"] == 0 and got["here"] == got["all"]
    if two:  # half here, the child failed: then all of them here
        assert out["failed"]["same"] and out["failed"]["here"] == out["runs"]["all"][::2] + \
            out["runs"]["all"]
