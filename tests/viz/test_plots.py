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

    def keep(fig, path, dpi=110):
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


@pytest.mark.parametrize("kind", ["runs", "whipple"])
def test_a_warmed_up_figure_is_pixel_for_pixel_a_fresh_one(kind, tmp_path):
    model = robi.load("thesis-2006")
    if kind == "runs":
        run = robi.simulate(robi.RobiModel(model), 2.0, 40.0)
        draw = plots.plot_run
    else:
        run = robi.simulation.simulate(robi.model_of(model, "whipple"), 2.0, 4.5, lean0=0.01)
        draw = plots.plot_whipple_run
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
    with pytest.raises(ValueError, match="allowed: runs, whipple"):
        plots.warm_up("eigenvalues")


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
