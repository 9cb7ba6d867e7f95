"""The study, control, rider and hands-free reports as a reader sees them: Chromium at 1,280 px
and phone width.

No horizontal overflow, no raw reStructuredText in the text, every figure drawn.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robi.bicycle import load
from robi.study._report import rst_to_html

pytestmark = pytest.mark.slow  # the whole file: `make check` leaves it out

CHROMIUM = Path("/usr/bin/chromium")
RAW = ("**", "``", ":func:", ":mod:", ":data:", ":class:", ":meth:")


def test_docstring_markup_becomes_html():
    text = ("Intro with ``code`` and :func:`robi.simulate`.\n\n* **bold**: *italic* words;\n"
            "  continued\n* second <item> & more\n\nLast :data:`~robi.x` paragraph.")
    out = rst_to_html(text)
    assert out == ("<p>Intro with <code>code</code> and <code>robi.simulate</code>.</p>\n"
                   "<ul><li><b>bold</b>: <i>italic</i> words; continued</li>"
                   "<li>second &lt;item&gt; &amp; more</li></ul>\n"
                   "<p>Last <code>robi.x</code> paragraph.</p>")
    assert not any(raw in out for raw in RAW)


@pytest.fixture(scope="module")
def reports(tmp_path_factory) -> list[Path]:
    from robi.study.control import ControlOptions, run_control_study, write_control_report
    from robi.study.thesis import StudyOptions, run_study, write_report

    folder = tmp_path_factory.mktemp("reports")
    bike = load("thesis-2006")
    res, runs = run_study(bike, StudyOptions(omegas=(20, 40, 60), omegas_rider=(40,),
                                             t_end=4.0))
    study = write_report(res, runs, folder / "study", bicycle=bike)
    opt = ControlOptions(speeds=(2.0, 4.0), models=("robi",), controllers=("lqr",))
    components = load("robi-components")
    control = write_control_report(run_control_study(components, opt), folder / "control",
                                   components, opt)
    from robi.study.handsfree import HandsFreeOptions, run_hands_free_study, write_hands_free_report
    from robi.study.rider import RiderStudyOptions, run_rider_study, write_rider_report

    rider = write_rider_report(run_rider_study(bike, RiderStudyOptions(
        omegas=(30.0, 60.0), stiffness=(100.0, 400.0), damping=(0.0, 20.0),
        rider_masses=(70.0,), t_end=4.0)), folder / "rider")
    hands = write_hands_free_report(run_hands_free_study(bike, HandsFreeOptions(
        speeds=(2.0, 5.0), schemes=("hands-free", "steer"), bisections=3), workers=1),
        folder / "hands-free")
    return [study, control, rider, hands]


@pytest.mark.parametrize("width", [1280, 390])
def test_reports_fit_the_page_and_show_no_raw_markup(reports, width):
    from playwright.sync_api import sync_playwright

    assert CHROMIUM.exists(), "Debian's chromium is not installed: run `make test`"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM),
                                    args=["--headless=new", "--no-sandbox", "--disable-gpu"])
        try:
            for report in reports:
                page = browser.new_page(viewport={"width": width, "height": 900})
                page.goto(report.as_uri())
                # before: 1,490 and 2,508 px wide (one <pre> line did not wrap)
                assert page.evaluate("document.documentElement.scrollWidth") <= width, report
                text = page.evaluate("document.body.innerText")
                assert "Definitions" in text
                assert not [raw for raw in RAW if raw in text], report  # before: raw RST
                sizes = page.evaluate("[...document.images].map(i => [i.naturalWidth, "
                                      "i.getBoundingClientRect().width])")
                assert sizes and all(n > 600 and 0 < shown <= width for n, shown in sizes)
                page.close()
        finally:
            browser.close()


def test_study_figures_keep_their_legends_inside():
    """The study's panels leave fixed room for their legends (no constrained layout, 0.3 s a
    figure): with every speed of the default study, no legend is cut off or covers a curve."""
    from _helpers import legends_inside
    from robi.study.thesis import StudyOptions, _figures, run_study

    res, runs = run_study(load("thesis-2006"), StudyOptions(t_end=3.0))
    for make in _figures(res, runs):
        legends_inside(make()[1])


def test_log_axes_label_decades_in_plain_text():
    """Decades as "10⁻³" text, minor ticks at 2 and 5 (before: mathtext labels and eight minor
    ticks a decade, half the drawing of the study's RMSE figure); narrow spans keep
    matplotlib's own ticks."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from robi.study._report import _power_of_ten, plain_log_ticks

    assert [_power_of_ten(x) for x in (1e-3, 1.0, 10.0, 1e12, 2e-3, 0.0, -10.0)] == [
        "10⁻³", "10⁰", "10¹", "10¹²", "", "", ""]
    fig = Figure()
    wide, narrow = fig.subplots(1, 2)
    wide.semilogy([1, 2, 3], [3e-5, 1e-2, 2.0])
    narrow.semilogy([1, 2, 3], [2.0, 5.0, 9.0])
    plain_log_ticks(wide.yaxis)
    plain_log_ticks(narrow.yaxis)
    FigureCanvasAgg(fig).draw()
    lo, hi = wide.get_ylim()
    shown = [t.get_text() for t in wide.get_yticklabels() if lo <= t.get_position()[1] <= hi]
    assert shown == ["10⁻⁴", "10⁻³", "10⁻²", "10⁻¹", "10⁰"], shown
    minor = [m for m in wide.yaxis.get_minorticklocs() if lo <= m <= hi]
    assert np.allclose(sorted({round(m / 10 ** np.floor(np.log10(m)), 6) for m in minor}),
                       [2, 5])
    assert not any(t.get_text() for t in wide.yaxis.get_minorticklabels())
    # under two decades: matplotlib's formatter, which labels minor ticks there
    assert type(narrow.yaxis.get_major_formatter()).__name__ == "LogFormatterSciNotation"


def test_the_study_rmse_figure_has_no_mathtext():
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from robi.study.thesis import StudyOptions, _figures, run_study

    res, runs = run_study(load("thesis-2006"), StudyOptions(t_end=3.0))
    fig = _figures(res, runs)[3]()[1]
    FigureCanvasAgg(fig).draw()
    labels = [t.get_text() for ax in fig.axes for t in ax.get_yticklabels()]
    assert any(label.startswith("10") for label in labels)
    assert not any("$" in label for label in labels), labels
