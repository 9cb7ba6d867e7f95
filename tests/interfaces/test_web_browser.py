"""The GUI in a real browser: Playwright driving Debian's headless Chromium (/usr/bin/chromium)
against ``robi serve``'s app on loopback. ``make test`` builds the front end and installs
Chromium first."""

from __future__ import annotations

import io
import json
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from _helpers import browser_page, live_server
from robi.interfaces.web.app import STATIC, create_app

pytestmark = pytest.mark.slow  # the whole file: `make check` leaves it out

@pytest.fixture(scope="module")
def server(tmp_path_factory):
    assert (STATIC / "index.html").exists(), "the front end is not built: run `make test`"
    with live_server(create_app(tmp_path_factory.mktemp("data"), warm_up=True)) as url:
        yield url


@pytest.fixture(scope="module")
def page(server):
    with browser_page(server) as pg:
        yield pg


def _total_mass(page) -> float:
    return float(page.inner_text("td[data-mass='total']"))


def _wait_mass_change(page, old: float) -> float:
    page.wait_for_function(f"Number(document.querySelector(\"td[data-mass='total']\")"
                           f".innerText) !== {old}", timeout=20_000)
    return _total_mass(page)


def _preset(page, name: str) -> None:
    """Load a preset and wait until the form shows it (not the one before)."""
    page.select_option("#preset", name)
    page.wait_for_selector(f"body[data-preset='{name}']", timeout=20_000)


def _stability_shown(page) -> None:
    """Wait until the eigenvalue view shows the latest recompute asked for (none pending)."""
    page.wait_for_selector("body[data-stability-pending='0']", timeout=30_000)


def _run(page, n: int) -> None:
    """Click Run; wait for plot ``n`` and for the run's end (its outcome shown, listed)."""
    ended = int(page.get_attribute("body", "data-ended") or 0)
    page.click("#run")
    page.wait_for_selector(f"body[data-plotted='{n}']", timeout=120_000)
    page.wait_for_selector(f"body[data-ended='{ended + 1}']", timeout=120_000)


def _says(page, element: str, text: str, how: str = "startsWith",
          timeout: float = 30_000) -> None:
    """Wait until the element's text starts with (or, ``how="includes"``, holds) ``text``."""
    page.wait_for_function(f"document.getElementById({json.dumps(element)}).innerText"
                           f".{how}({json.dumps(text)})", timeout=timeout)


def _trace(page, name: str) -> np.ndarray:
    y = page.evaluate("Array.from(document.getElementById('plot-grid').traces"
                      f".find(t => t.name === '{name}').y)")
    return np.array(y, dtype=float)


def _canvas_pixels(page) -> np.ndarray:
    """The 3D view's pixels, once it has drawn all the page has told it (it draws in a worker)."""
    from matplotlib.image import imread

    page.wait_for_function("(d => d.sent === d.shown)(document.getElementById('view3d').dataset)",
                           timeout=20_000)
    return imread(io.BytesIO(page.locator("#view3d canvas").screenshot()), format="png")


def test_a_bad_value_shows_its_message(page):
    field = page.locator("input[data-path='geometry.wheel_radius']")
    good = field.input_value()
    field.fill("-1")
    msg = page.locator("input[data-path='geometry.wheel_radius'] ~ .field-error")
    msg.wait_for(timeout=20_000)
    assert "greater than 0" in msg.inner_text()
    field.fill(good)
    page.wait_for_selector("body[data-bicycle-ok='1']", timeout=20_000)
    assert page.locator(".field-error").count() == 0


def test_rider_mass_changes_the_links_then_the_run(page):
    before = _total_mass(page)
    page.check("input[data-toggle='rider']")
    page.fill("input[data-path='rider.mass']", "60")
    # ticking the rider first shows its default 50.5 kg: wait for the 60 kg, not any change
    page.wait_for_function(f"Math.abs(Number(document.querySelector(\"td[data-mass='total']\")"
                           f".innerText) - {before + 60.0}) < 2e-3", timeout=20_000)
    with_rider = _total_mass(page)
    assert with_rider == pytest.approx(before + 60.0, abs=2e-3)
    _run(page, 1)
    lean60 = _trace(page, "lean")
    assert lean60.size > 50
    page.fill("input[data-path='rider.mass']", "90")
    assert _wait_mass_change(page, with_rider) == pytest.approx(before + 90.0, abs=2e-3)
    _run(page, 2)
    lean90 = _trace(page, "lean")
    n = min(lean60.size, lean90.size)
    assert np.max(np.abs(lean90[:n] - lean60[:n])) > 1e-4  # the plots changed
    panels = page.get_attribute("#plot-grid", "data-panels")
    for title in ("lean", "steer", "wheel rate ω", "inertial terms D q̈",
                  "gravity terms c", "Coriolis & centrifugal h", "energy per part",
                  "total energy"):
        assert title in panels
    assert "input torques" not in panels  # every torque zero: no panel of zeros
    assert not page.errors


def test_runs_overlay_to_compare(page):
    boxes = page.locator("#runs li input[type='checkbox']")
    assert boxes.count() >= 2
    n = int(page.get_attribute("body", "data-plotted"))
    boxes.nth(0).check()
    page.wait_for_selector(f"body[data-plotted='{n + 1}']", timeout=20_000)
    boxes.nth(1).check()
    page.wait_for_selector(f"body[data-plotted='{n + 2}']", timeout=20_000)
    traces = page.evaluate("document.getElementById('plot-grid').traces.map(t => ({name: t.name, "
                           "meta: t.meta, colour: t.colour, dash: t.dash, panel: t.panel}))")
    lean = [t for t in traces if t["name"] == "lean"]
    assert len({t["meta"] for t in lean}) == 2  # rider 60 kg and 90 kg, side by side
    # one scheme: colour = run, dash = series
    assert len({t["colour"] for t in lean}) == 2
    rates = {(t["meta"].split()[0], t["name"]): t for t in traces
             if t["name"] in ("lean_rate", "steer_rate")}
    assert rates[("#1", "lean_rate")]["colour"] == rates[("#1", "steer_rate")]["colour"]
    assert rates[("#1", "lean_rate")]["dash"] != rates[("#1", "steer_rate")]["dash"]
    assert rates[("#2", "lean_rate")]["dash"] == rates[("#1", "lean_rate")]["dash"]
    # the legend, below each chart (never over the curves), names each run's curve
    legend = page.evaluate("[...document.querySelectorAll('#plot-grid .plot-panel')].find(p => "
                           "p.querySelector('.plot-title b').textContent === 'lean')"
                           ".querySelectorAll('.u-legend .u-series:not(:first-child) .u-label')"
                           ".length")
    assert legend == 2
    boxes_below = page.evaluate("[...document.querySelectorAll('#plot-grid .plot-panel')].every("
                                "p => p.querySelector('.u-legend').getBoundingClientRect().top >= "
                                "p.querySelector('canvas').getBoundingClientRect().bottom - 1)")
    assert boxes_below
    assert page.locator("#run-key .run-key").count() == 2
    boxes.nth(0).uncheck()
    boxes.nth(1).uncheck()
    page.wait_for_selector(f"body[data-plotted='{n + 4}']", timeout=20_000)


def test_the_3d_view_draws_and_moves(page):
    # drawn in a worker, three.js and all: the page's thread never compiles a shader (before:
    # 0.4-0.5 s of it held by the first frame) and never loads the page-side copy of the scene
    assert page.get_attribute("#view3d", "data-drawing") == "worker"
    assert not page.evaluate("performance.getEntriesByType('resource').some(e => "
                             "e.name.includes('scene3d'))")
    first = _canvas_pixels(page)
    background = np.array([0xDF, 0xE8, 0xF0]) / 255.0
    differs = np.abs(first[..., :3] - background).max(axis=-1) > 0.08
    assert differs.mean() > 0.02  # the bicycle and the grid, not a blank canvas
    colours = np.unique((first[..., :3] * 255).astype(int).reshape(-1, 3), axis=0)
    assert len(colours) > 50
    last = page.evaluate("document.getElementById('scrub').max")
    page.fill("#scrub", last)
    page.dispatch_event("#scrub", "input")
    moved = _canvas_pixels(page)
    assert np.abs(moved - first).max() > 0.2  # the bicycle fell: a different picture
    page.fill("#scrub", "0")
    page.dispatch_event("#scrub", "input")
    page.click("#play")
    page.wait_for_function("document.getElementById('clock').innerText !== 't = 0.000 s'",
                           timeout=10_000)


@pytest.mark.parametrize("without", ["OffscreenCanvas", "WebGL in a worker"])
def test_the_3d_view_draws_on_the_page_where_a_worker_cannot(page, server, without):
    """Without OffscreenCanvas, or with a worker that reports it cannot draw, the view is
    drawn on the page's thread instead (three.js loaded there then), with the bicycle."""
    script = ("delete HTMLCanvasElement.prototype.transferControlToOffscreen;"
              if without == "OffscreenCanvas" else
              "window.Worker = class { constructor() {} terminate() {} postMessage() {"
              " setTimeout(() => this.onmessage({data: {kind: 'failed', message: 'test'}})); } };")
    other = page.context.browser.new_page(viewport={"width": 1400, "height": 900})
    try:
        other.add_init_script(script)
        errors: list[str] = []
        other.on("pageerror", lambda e: errors.append(str(e)))
        other.goto(server)
        other.wait_for_selector("body[data-ready='1']", timeout=60_000)
        other.wait_for_selector("#view3d[data-drawing='page']", timeout=20_000)
        pixels = _canvas_pixels(other)
        background = np.array([0xDF, 0xE8, 0xF0]) / 255.0
        assert (np.abs(pixels[..., :3] - background).max(axis=-1) > 0.08).mean() > 0.02
        assert other.locator("#view3d canvas").count() == 1  # a fresh one, in the old's place
        assert not errors
    finally:
        other.close()


def test_a_download_arrives(page, tmp_path):
    import xarray as xr

    with page.expect_download() as info:
        page.locator("#runs li").first.locator("a[data-download='nc']").click()
    download = info.value
    assert download.suggested_filename.endswith(".nc")
    path = tmp_path / download.suggested_filename
    download.save_as(path)
    with xr.open_dataset(path) as ds:
        assert ds.lean.attrs["units"] == "rad" and ds.sizes["time"] > 50


def test_a_run_is_plotted_while_its_file_is_saved(page, monkeypatch):
    """The plots come when the results are computed; the status says done once saved."""
    from robi.integrate import result

    release, real = threading.Event(), result.write_atomic

    def held(path, data):  # the server's save waits until the page has plotted
        assert release.wait(60)
        return real(path, data)

    n = int(page.get_attribute("body", "data-plotted") or 0)
    box = page.locator("#runs li input[type='checkbox']").first
    box.check()  # overlaid on an earlier run: the plots' key names each run
    page.wait_for_selector(f"body[data-plotted='{n + 1}']", timeout=20_000)
    monkeypatch.setattr(result, "write_atomic", held)
    page.fill("#run-name", "plotted early")
    try:
        page.click("#run")
        # before: no plot until the run's row said done, after its file was written
        page.wait_for_selector(f"body[data-plotted='{n + 2}']", timeout=30_000)
        assert page.inner_text("#run-status").startswith("running")
        assert "plotted early" in page.inner_text("#run-key")  # named before the list came
    finally:
        release.set()
    page.wait_for_function("document.getElementById('run-status').innerText.startsWith('done')",
                           timeout=30_000)
    page.wait_for_function("[...document.querySelectorAll('#runs li')].some(li => "
                           "li.innerText.includes('plotted early'))", timeout=30_000)
    page.fill("#run-name", "")
    page.locator("#runs li input[type='checkbox']:checked").uncheck()
    page.wait_for_selector(f"body[data-plotted='{n + 3}']", timeout=20_000)


def test_a_bad_torque_is_refused_beside_its_field(page):
    page.fill("input[data-run='torques.lean']", "__import__('os')")
    page.click("#run")
    msg = page.locator("input[data-run='torques.lean'] ~ .field-error")
    msg.wait_for(timeout=20_000)
    assert "not allowed" in msg.inner_text()
    page.fill("input[data-run='torques.lean']", "0")


def test_a_controller_keeps_the_whipple_bicycle_up(page):
    page.select_option("#model", "whipple")
    page.fill("input[data-run='initial.speed']", "2.5")
    page.fill("input[data-run='initial.lean0']", "10")  # degrees
    page.select_option("[data-ctrl='kind']", "lqr")
    page.click("#design")
    page.wait_for_selector("#design-out[data-stable='true']", timeout=20_000)
    assert "continuous closed loop λ" in page.inner_text("#design-out")
    n = int(page.get_attribute("body", "data-plotted"))
    _run(page, n + 1)
    lean = _trace(page, "lean")
    assert abs(lean[0]) == pytest.approx(math.radians(10), abs=1e-9)
    assert np.max(np.abs(lean[-50:])) < 0.01
    assert "controller torques" in page.get_attribute("#plot-grid", "data-panels")
    assert not page.errors


def test_run_bar_outcome_refusal_and_narrow_layout(page):
    """The Run button and the outcome stay in sight; an invalid bicycle is refused beside the
    button with links to its fields; panels stack at phone width (issue 12, first steps)."""
    page.set_viewport_size({"width": 1400, "height": 900})
    try:
        box = page.evaluate("(() => { const r = document.getElementById('run')"
                            ".getBoundingClientRect(); return [r.top, r.bottom, innerHeight]; })()")
        assert 0 <= box[0] and box[1] <= box[2]  # before: 1,626 px down the panel
        field = page.locator("input[data-path='geometry.wheel_radius']")
        good = field.input_value()
        field.fill("-1")
        page.wait_for_selector("body[data-bicycle-ok='0']", timeout=20_000)
        assert "stale" in page.get_attribute("#links", "class")
        page.click("#run")
        refusal = page.locator("#run-error")
        assert "Not run: the bicycle has invalid fields" in refusal.inner_text()
        link = page.locator("#run-error a[data-field='geometry.wheel_radius']")
        link.click()
        assert page.evaluate("document.activeElement.dataset.path") == "geometry.wheel_radius"
        assert page.evaluate("getComputedStyle(document.querySelector('.field-error')).color") \
            == "rgb(176, 0, 32)"  # red, not the grey of the labels
        field.fill(good)
        page.wait_for_selector("body[data-bicycle-ok='1']", timeout=20_000)
        assert "stale" not in (page.get_attribute("#links", "class") or "")
        n = int(page.get_attribute("body", "data-plotted") or 0)
        _run(page, n + 1)
        outcome = page.inner_text("#outcome")
        assert "Simulated to t =" in outcome and ("done" in outcome or "cancelled" in outcome)
        page.set_viewport_size({"width": 390, "height": 844})
        # the plots follow the window (the charts are resized a moment later)
        try:
            page.wait_for_function("document.documentElement.scrollWidth <= 390",
                                   timeout=10_000)
        except Exception:
            wide = page.evaluate("[...document.querySelectorAll('body *')].filter(e => "
                                 "e.getBoundingClientRect().right > 392).slice(0, 8).map(e => "
                                 "e.tagName + '#' + e.id + ' ' + "
                                 "Math.round(e.getBoundingClientRect().right))")
            raise AssertionError(f"wider than the screen: {wide}") from None
        widths = page.evaluate("['side', 'content', 'view3d'].map(id => document"
                               ".getElementById(id).getBoundingClientRect().width)")
        assert widths[0] <= 390 and widths[1] >= 350 and widths[2] >= 330  # before: 0 px
        charts = page.evaluate("[...document.querySelectorAll('#plot-grid canvas')].map(c => "
                               "c.getBoundingClientRect().width)")
        assert charts and min(charts) >= 300  # one column of plots, each as wide as the screen
        box = page.evaluate("document.getElementById('run').getBoundingClientRect().bottom")
        assert box <= 844  # the run bar sticks to the bottom of the screen
    finally:
        page.set_viewport_size({"width": 1500, "height": 1100})


def test_a_leaning_rider_from_the_form(page):
    """Tick the rider's hinge: the run has the rider's lean, and its upper body moves apart."""
    _preset(page, "robi-components")
    page.wait_for_selector("input[data-toggle='rider']", timeout=20_000)
    page.select_option("#model", "robi")  # an earlier test ran the Whipple bicycle under LQR
    page.select_option("[data-ctrl='kind']", "none")
    try:
        if not page.is_checked("input[data-toggle='rider']"):
            page.check("input[data-toggle='rider']")
        page.fill("input[data-path='rider.mass']", "70")
        page.check("input[data-toggle='rider.hinge']")  # opens: the user asked for it
        page.fill("input[data-path='rider.hinge.stiffness']", "300")
        page.wait_for_selector("body[data-bicycle-ok='1']", timeout=20_000)
        # the run panel now offers the rider's start and hip torque
        page.fill("input[data-run='initial.rider_lean0']", "10")  # degrees
        page.fill("input[data-run='torques.rider_lean']", "sine:amplitude=3,frequency=1")
        n = int(page.get_attribute("body", "data-plotted") or 0)
        _run(page, n + 1)
        lean = np.array(page.evaluate(  # alone, or beside runs left ticked for comparison
            "Array.from(document.getElementById('plot-grid').traces.filter(t => t.name === "
            "'rider_lean').at(-1).y)"), dtype=float)
        assert lean.size > 10 and np.isfinite(lean).all()
        assert lean[0] == pytest.approx(math.radians(10))
        assert "rider lean" in page.get_attribute("#plot-grid", "data-panels")
        assert not page.errors
    finally:  # leave the page as the other tests expect it
        for name in ("initial.rider_lean0", "torques.rider_lean"):
            if page.is_visible(f"input[data-run='{name}']"):
                page.fill(f"input[data-run='{name}']", "0")
        for box in ("rider.hinge", "rider"):
            if page.is_visible(f"input[data-toggle='{box}']"):
                page.uncheck(f"input[data-toggle='{box}']")
    assert not page.is_visible("input[data-run='initial.rider_lean0']")  # nobody leans now


def test_hands_free_balance_from_the_form(page):
    """The rolling bicycle at 4 m/s, balanced by the rider's hip alone: the LQR torques chosen
    in the controller box, the hip limited; the lean dies out and only the hip torque acts."""
    _preset(page, "thesis-2006")
    page.wait_for_selector("input[data-toggle='rider']", timeout=20_000)
    assert not page.is_visible("#ctrl-actuators")  # nobody leans yet
    try:
        if not page.is_checked("input[data-toggle='rider']"):
            page.check("input[data-toggle='rider']")
        page.fill("input[data-path='rider.mass']", "70")
        page.check("input[data-toggle='rider.hinge']")
        page.fill("input[data-path='rider.hinge.stiffness']", "400")
        page.fill("input[data-path='rider.hinge.damping']", "20")
        page.wait_for_selector("body[data-bicycle-ok='1']", timeout=20_000)
        page.select_option("#model", "whipple")
        page.fill("input[data-run='initial.speed']", "4")
        page.fill("input[data-run='initial.lean0']", "3")
        page.fill("[data-run='solver.t_end']", "8")
        page.select_option("[data-ctrl='kind']", "lqr")
        page.select_option("#ctrl-actuators", "rider_lean")
        page.fill("input[data-ctrl-limit='3']", "150")
        n = int(page.get_attribute("body", "data-plotted") or 0)
        _run(page, n + 1)
        def last(name: str) -> np.ndarray:  # this run's trace (earlier runs may be shown too)
            return np.array(page.evaluate(
                "Array.from(document.getElementById('plot-grid').traces.filter(t => t.name === "
                f"'{name}').at(-1).y)"), dtype=float)

        lean = last("lean")
        assert abs(lean[0] - math.radians(3)) < 1e-9 and abs(lean[-1]) < math.radians(0.5)
        hip = last("control_torque rider_lean")
        assert 1.0 < np.abs(hip).max() <= 150.0
        assert not np.any(last("control_torque steer"))  # hands free
        assert not page.errors
    finally:
        page.select_option("[data-ctrl='kind']", "none")
        page.select_option("#ctrl-actuators", "")
        page.fill("input[data-ctrl-limit='3']", "")
        page.fill("input[data-run='initial.lean0']", "0")
        page.select_option("#model", "robi")
        for box in ("rider.hinge", "rider"):
            if page.is_visible(f"input[data-toggle='{box}']"):
                page.uncheck(f"input[data-toggle='{box}']")


def test_a_busy_server_is_waited_for_not_shown(page):
    """The server runs two analyses at once and answers 429 with Retry-After beyond that; the
    page waits its turn instead of showing "analyses are running" (a design clicked while the
    live eigenvalues and the drawing were computing did)."""
    _preset(page, "thesis-2006")
    page.evaluate("""() => {
      const real = window.fetch;
      window.__busy = 0;
      window.fetch = (url, init) => {
        if (String(url).includes('/api/control/design') && window.__busy < 1) {
          window.__busy++;
          return Promise.resolve(new Response(JSON.stringify({detail: 'busy'}),
            {status: 429, headers: {'Retry-After': '1', 'content-type': 'application/json'}}));
        }
        return real(url, init);
      };
    }""")
    try:
        page.select_option("[data-ctrl='kind']", "lqr")
        page.evaluate("() => { const o = document.getElementById('design-out'); "
                      "delete o.dataset.stable; o.textContent = ''; }")  # no earlier answer
        page.click("#design")
        page.wait_for_selector("#design-out[data-stable]", timeout=20_000)
        assert page.evaluate("window.__busy") == 1
        assert "gains K" in page.inner_text("#design-out")
    finally:
        page.select_option("[data-ctrl='kind']", "none")


def test_the_riders_arms_are_drawn(page):
    """Tick the hinge's arms: the 3D view draws the two arms between shoulders and grips."""
    _preset(page, "robi-components")
    page.wait_for_selector("input[data-toggle='rider']", timeout=20_000)
    try:
        if not page.is_checked("input[data-toggle='rider']"):
            page.check("input[data-toggle='rider']")
        page.check("input[data-toggle='rider.hinge']")
        page.check("input[data-toggle='rider.hinge.arms']")
        page.wait_for_selector("#view3d[data-ties='2']", timeout=20_000)
        assert page.is_visible("input[data-path='rider.hinge.arms.stiffness']")
        label = page.locator(".field", has=page.locator(
            "input[data-path='rider.hinge.arms.stiffness']")).locator("span").first.inner_text()
        assert label.endswith("/ N/m")
        assert not page.errors
    finally:
        for box in ("rider.hinge.arms", "rider.hinge", "rider"):
            if page.is_visible(f"input[data-toggle='{box}']"):
                page.uncheck(f"input[data-toggle='{box}']")
    page.wait_for_selector("#view3d[data-ties='0']", timeout=20_000)


def test_units_on_every_field_and_angles_in_degrees(page, tmp_path):
    """Each number shows its unit; an angle is entered in degrees and saved in radians."""
    _preset(page, "thesis-2006")
    tilt = page.locator("input[data-path='geometry.steer_axis_tilt']")
    tilt.wait_for(timeout=20_000)
    assert tilt.input_value() == "20"  # 0.3490658503988659 rad in the file
    label = page.locator(".field", has=tilt).locator("span").first.inner_text()
    assert label.endswith("/ °")
    numbers = page.locator("#form input[data-number]")
    units = [numbers.nth(i).get_attribute("data-unit") for i in range(numbers.count())]
    assert units and all(units), "a number without its unit"
    tilt.fill("22")
    page.wait_for_selector("body[data-bicycle-ok='1']", timeout=20_000)
    with page.expect_download() as info:
        page.click("#save-toml")
    text = Path(info.value.path()).read_text(encoding="utf-8")
    assert f"steer_axis_tilt = {math.radians(22)!r}" in text
    tilt.fill("95")  # beyond the vertical: the bound is said in degrees too
    msg = page.locator(".field", has=tilt).locator(".field-error")
    msg.wait_for(timeout=20_000)
    assert "90°" in msg.inner_text() and "95°" in msg.inner_text()
    tilt.fill("20")
    page.check("input[data-toggle='rider']")
    try:
        assert "50.5" in page.get_attribute("input[data-path='rider.mass']", "placeholder")
    finally:
        page.uncheck("input[data-toggle='rider']")


def test_eigenvalues_live_with_real_and_imaginary_parts_apart(page):
    """The view follows the bicycle as it is edited: Re and |Im| in two linked panels, the
    Whipple modes named, weave and capsize speeds marked."""
    _preset(page, "robi-components")
    page.select_option("#model", "robi")
    page.select_option("[data-ctrl='kind']", "none")
    page.wait_for_selector("body[data-bicycle-ok='1']", timeout=20_000)
    _stability_shown(page)
    _says(page, "sweep-status", "Whipple (rolling): self-stable")
    view = page.evaluate("document.getElementById('sweep-plot').view")
    assert view["panels"][0].startswith("Re λ") and view["panels"][1].startswith("|Im λ|")
    assert view["linkedSpeed"] and view["legend"] == ["Whipple (rolling)", "ROBI (thesis)"]
    assert any(t.startswith("weave ") for t in view["marks"])
    assert any(t.startswith("capsize ") for t in view["marks"])
    assert view["points"] > 1000  # 300 speeds, every mode of both models in both panels
    modes = page.get_attribute("#sweep-plot", "data-modes").split(",")
    assert {"weave", "capsize", "castering"} <= set(modes)
    # two canvas panels, drawn, as wide as the section; zooming one zooms the other
    panels = page.locator("#sweep-plot .uplot")
    assert panels.count() == 2
    assert all(panels.nth(k).bounding_box()["width"] > 300 for k in range(2))
    over = page.locator("#sweep-plot .uplot").nth(0).locator(".u-over")
    over.scroll_into_view_if_needed()
    box = over.bounding_box()
    page.mouse.move(box["x"] + 0.2 * box["width"], box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + 0.5 * box["width"], box["y"] + box["height"] / 2, steps=5)
    page.mouse.up()
    ranges = page.evaluate("document.getElementById('sweep-plot').view.speedRanges()")
    assert ranges[0] == ranges[1] and 1.0 < ranges[0][0] < ranges[0][1] < 6.0, ranges
    page.dblclick("#sweep-plot .uplot .u-over")
    ranges = page.evaluate("document.getElementById('sweep-plot').view.speedRanges()")
    assert ranges[0] == ranges[1] and ranges[0][0] < 0.5 and ranges[0][1] > 9.5, ranges
    # a model's key toggles its points in both panels
    shown = page.evaluate("document.getElementById('sweep-plot').view.shown()")
    page.click("#sweep-plot .stability-key:has-text('ROBI')")
    fewer = page.evaluate("document.getElementById('sweep-plot').view.shown()")
    assert fewer[0] < shown[0] and fewer[1] < shown[1]
    page.click("#sweep-plot .stability-key:has-text('ROBI')")
    assert page.evaluate("document.getElementById('sweep-plot').view.shown()") == shown
    # choosing a controller adds its closed loop, with no button pressed
    count = int(page.get_attribute("body", "data-stability"))
    page.select_option("[data-ctrl='kind']", "lqr")
    try:
        page.wait_for_selector(f"body:not([data-stability='{count}'])", timeout=30_000)
        # under load a recompute asked for before the choice may land first: wait for the
        # closed loop's own
        page.wait_for_function("(document.getElementById('sweep-plot').view.legend || [''])[0]"
                               ".startsWith('closed loop (robi)')", timeout=30_000)
        _stability_shown(page)
        legend = page.evaluate("document.getElementById('sweep-plot').view.legend")
        assert legend[0].startswith("closed loop (robi)") and legend[1:] == [
            "Whipple (rolling)", "ROBI (thesis)"]
    finally:
        page.select_option("[data-ctrl='kind']", "none")
    assert not page.errors
    before = page.inner_text("#sweep-status")
    wheelbase = page.locator("input[data-path='geometry.wheelbase']")
    old = wheelbase.input_value()
    try:
        wheelbase.fill("1.3")  # no button pressed: the view recomputes by itself
        page.wait_for_function("(s => s !== " + repr(before) + " && s.startsWith('Whipple'))"
                               "(document.getElementById('sweep-status').innerText)",
                               timeout=30_000)
        assert "self-stable from" in page.inner_text("#sweep-status")
    finally:
        wheelbase.fill(old)
        page.wait_for_selector("body[data-bicycle-ok='1']", timeout=20_000)


def test_a_measured_bicycle_loads_and_gives_the_published_speeds(page):
    """The measured bicycles of BicycleParameters and Meijaard's benchmark are presets: the
    benchmark's weave and capsize speeds in the eigenvalue view are the published 4.292 and
    6.024 m/s (Meijaard et al. 2007, Table 2); a measured inertia that is no body's is listed,
    greyed, with the reason."""
    options = page.evaluate("[...document.querySelectorAll('#preset option')].map(o => "
                            "[o.value, o.disabled, o.title, o.parentElement.label])")
    by_name = {o[0]: o for o in options}
    assert {"Benchmark", "Fisher", "Pista", "Browser"} <= set(by_name)
    assert by_name["Browser"][1] and "not a physical body" in by_name["Browser"][2]
    assert not by_name["Fisher"][1] and "measured" in by_name["Fisher"][3]
    try:
        _preset(page, "Benchmark")
        page.wait_for_selector("input[data-path='rear_wheel.radius']", state="attached",
                               timeout=20_000)
        assert float(page.input_value("input[data-path='rear_wheel.radius']")) == 0.3
        assert float(page.input_value("input[data-path='geometry.wheel_radius']")) == 0.35
        page.fill("#sweep-vmax", "10")
        _says(page, "sweep-status", "self-stable from 4.29", "includes")
        status = page.inner_text("#sweep-status")
        assert "self-stable from 4.29" in status and "6.02" in status, status
        _preset(page, "Fisher")  # a measured bicycle runs
        page.select_option("#model", "whipple")
        n = int(page.get_attribute("body", "data-plotted") or 0)
        _run(page, n + 1)
        assert _trace(page, "lean").size > 10
        assert not page.errors
    finally:
        page.select_option("#model", "robi")
        _preset(page, "robi-components")


def test_the_3d_view_follows_a_rolling_bicycle_and_stays_above_ground(page):
    """A Whipple run rolls ~40 m: the ground goes with it; the camera never dips below the
    ground, pans, and comes back with Reset view."""
    _preset(page, "robi-components")
    page.select_option("#model", "whipple")
    page.select_option("[data-ctrl='kind']", "none")
    page.fill("input[data-run='initial.speed']", "5")
    page.fill("input[data-run='initial.lean0']", "0")
    page.wait_for_selector("body[data-bicycle-ok='1']", timeout=20_000)
    n = int(page.get_attribute("body", "data-plotted") or 0)
    _run(page, n + 1)
    page.wait_for_selector(f"body[data-scene='{n + 1}']", timeout=30_000)
    last = page.evaluate("document.getElementById('scrub').max")
    page.fill("#scrub", last)
    page.dispatch_event("#scrub", "input")
    x = _trace(page, "x_rear") if page.evaluate(
        "document.getElementById('plot-grid').traces.some(t => t.name === 'x_rear')") else None
    grid_x = float(page.get_attribute("#view3d", "data-grid-x"))
    assert grid_x > 20.0  # it rode on: the ground came along (before: a 20 m grid at 0)
    if x is not None:
        assert abs(grid_x - x[-1]) < 1.0
    first = float(page.get_attribute("#view3d", "data-camera-z"))
    box = page.locator("#view3d canvas").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx, cy - 400, steps=8)  # tilt down as far as it goes
    page.mouse.up()
    assert float(page.get_attribute("#view3d", "data-camera-z")) > 0.0
    page.keyboard.down("Shift")
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 120, cy, steps=4)  # pan
    page.mouse.up()
    page.keyboard.up("Shift")
    page.click("#reset-view")
    assert float(page.get_attribute("#view3d", "data-camera-z")) == pytest.approx(first, abs=1e-3)
    page.select_option("#model", "robi")


def test_the_form_is_grouped_for_a_cyclist(page, tmp_path):
    """Geometry, frame, components and rider first; gravity and the DH-frame links in an
    advanced section (closed for a bicycle of parts), whose bad field a refusal still opens and
    focuses."""
    _preset(page, "thesis-2006")  # links only: the links are the bicycle, shown open
    page.wait_for_selector("fieldset[data-section='advanced']", timeout=20_000)
    assert "collapsed" not in page.get_attribute("fieldset[data-section='advanced']", "class")
    _preset(page, "robi-components")
    page.wait_for_selector("fieldset[data-section='advanced']", timeout=20_000)
    order = page.evaluate("[...document.querySelector('#form > fieldset').children]"
                          ".map(e => e.dataset?.section ?? e.dataset?.path ?? "
                          "e.querySelector(':scope > label [data-toggle]')?.dataset.toggle "
                          "?? e.tagName)")
    assert order.index("geometry") < order.index("rider") < order.index("advanced")
    advanced = page.locator("fieldset[data-section='advanced']")
    assert "collapsed" in advanced.get_attribute("class")
    assert not page.is_visible("input[data-path='gravity']")
    marker = page.evaluate("getComputedStyle(document.querySelector("
                           "\"fieldset[data-section='advanced'] > legend\"), '::before').content")
    assert "▸" in marker  # a closed section says it opens
    page.click("fieldset[data-section='advanced'] > legend")
    assert page.is_visible("input[data-toggle='rear_part']")  # the DH-frame links, optional
    gravity = page.locator("input[data-path='gravity']")
    gravity.fill("-1")
    page.wait_for_selector("body[data-bicycle-ok='0']", timeout=20_000)
    page.click("fieldset[data-section='advanced'] > legend")  # closed again
    page.click("#run")
    page.click("#run-error a[data-field='gravity']")
    assert page.evaluate("document.activeElement.dataset.path") == "gravity"
    gravity.fill("9.81")
    page.wait_for_selector("body[data-bicycle-ok='1']", timeout=20_000)


def test_side_and_top_views_follow_the_edits(page):
    """The library's drawing (SVG) of the bicycle being edited, redrawn after an edit."""
    _preset(page, "robi-components")
    page.wait_for_function("Number(document.body.dataset.drawn) > 0", timeout=30_000)
    time.sleep(1.0)  # a redraw still on its way (the preset's) lands first
    first = page.get_attribute("#drawing", "src")
    assert first.startswith("data:image/svg+xml") and "svg" in first
    assert page.evaluate("document.getElementById('drawing').naturalWidth") > 300
    wheelbase = page.locator("input[data-path='geometry.wheelbase']")
    old = wheelbase.input_value()
    try:
        wheelbase.fill("1.3")
        page.wait_for_function("document.getElementById('drawing').src !== " + repr(first),
                               timeout=30_000)
    finally:
        wheelbase.fill(old)
        page.wait_for_selector("body[data-bicycle-ok='1']", timeout=20_000)


def test_the_api_docs_render_offline(page, server):
    """/docs draws the operations from the package's own Swagger UI files: every request the
    page makes goes to this server (a CDN would leave it blank offline)."""
    hosts: set[str] = set()
    page.on("request", lambda r: hosts.add(r.url.split("/")[2]))
    try:
        page.goto(server + "/docs")
        page.wait_for_selector(".opblock-summary", timeout=30_000)
        ops = page.locator(".opblock-summary-path").all_inner_texts()
        assert any("/api/runs" in o for o in ops) and any("/api/presets" in o for o in ops)
        assert hosts == {server.split("/")[2]}, hosts
    finally:
        page.goto(server)
        page.wait_for_selector("body[data-ready='1']", timeout=60_000)


def test_the_steady_turn_panel_solves_a_turn_and_draws_the_hands_free_circles(page):
    """Benchmark, 4 m/s, a lean of 0.2 rad typed in degrees: the panel says the library's
    steer (in degrees) and torque, a stable turn; a bad speed is refused with its field; the
    hands-free circles are drawn, from the capsize speed, with their fold."""
    import math

    try:
        _preset(page, "Benchmark")
        turns = int(page.get_attribute("body", "data-turn") or 0)
        page.fill("#turn-speed", "4")
        page.fill("#turn-lean", repr(math.degrees(0.2)))
        page.click("#turn-solve")
        page.wait_for_selector(f"body[data-turn='{turns + 1}']", timeout=30_000)
        said = page.inner_text("#turn-out")
        assert "steer 7.667°" in said and "steer torque -0.3893 N m (out of the turn)" in said
        assert page.get_attribute("#turn-out", "data-stable") == "true"
        page.fill("#turn-speed", "fast")
        page.click("#turn-solve")
        _says(page, "turn-out", "speed")
        page.fill("#turn-speed", "4")
        page.click("#turn-branch")
        page.wait_for_selector("body[data-branch]", timeout=30_000)
        text = page.inner_text("#turn-branch-out")
        assert "leave straight running at 6.024 m/s" in text and "folds back at a lean of" in text
        assert page.locator("#turn-plot .uplot").count() == 1
        # the steer-torque map: each lean's reversal speed said, a line per lean drawn
        page.fill("#map-leans", "3, 11.5")
        page.click("#map-draw")
        page.wait_for_selector("body[data-map]", timeout=30_000)
        said = page.inner_text("#map-out")
        assert "3.0°: 6.017 m/s" in said and "11.5°: 5.907 m/s" in said
        assert page.locator("#map-plot .uplot").count() == 1
        page.fill("#map-leans", "3, steep")
        page.click("#map-draw")
        _says(page, "map-out", "leans")
        assert not page.errors
    finally:
        page.fill("#map-leans", "3, 6, 11.5, 17")
        _preset(page, "robi-components")


def test_the_course_panel_rides_a_course_and_draws_its_track(page):
    try:
        _preset(page, "Benchmark")
        rides = int(page.get_attribute("body", "data-course") or 0)
        page.select_option("#course-name", "slalom")
        page.fill("#course-speed", "5")
        page.click("#course-ride")
        page.wait_for_selector(f"body[data-course='{rides + 1}']", timeout=60_000)
        said = page.inner_text("#course-out")
        from robi.course import preset
        from robi.models import model_of
        from robi.study.courses import ride
        from robi.whipple.measured import measured_bicycle

        here = ride(model_of(measured_bicycle("Benchmark"), "whipple"), preset("slalom"), 5.0,
                    limits=[50.0]).attrs["lateral_max"]
        assert said.startswith("slalom: finished") and f"largest {here:.3f} m" in said
        assert page.get_attribute("#course-out", "data-finished") == "true"
        assert page.locator("#course-plot .uplot").count() == 1
        assert page.evaluate("document.getElementById('course-plot').view.points") > 100
        # the ride in the 3D view, the course on its ground, and the player plays it
        assert int(page.get_attribute("#view3d", "data-course") or 0) > 100
        assert page.inner_text("#outcome").startswith("Course slalom: finished")
        frames = int(page.get_attribute("#scrub", "max"))
        assert frames > 1000
        page.click("#course-play")
        page.wait_for_function("Number(document.getElementById('scrub').value) > 50",
                               timeout=30_000)
        page.click("#play")  # pause
        # the course file edited: refused in words beside it, then ridden as edited
        page.select_option("#course-name", "circle")
        page.click("#course-file-box summary")
        text = page.input_value("#course-file")
        page.fill("#course-file", text.replace("radius = 8.0", "radius = 0.5"))
        assert page.inner_text("#course-edited").startswith("edited")
        page.click("#course-ride")
        page.wait_for_selector("#course-file-box .field-error", timeout=30_000)
        assert "segments.1.arc.radius" in page.inner_text("#course-file-box .field-error")
        page.fill("#course-file", text.replace("radius = 8.0", "radius = 12.0"))
        page.click("#course-ride")
        page.wait_for_selector(f"body[data-course='{rides + 2}']", timeout=60_000)
        assert page.evaluate("document.getElementById('course-plot').view.span") > 20.0
        page.fill("#course-speed", "slow")
        page.click("#course-ride")
        _says(page, "course-out", "speed")
        # a bicycle loaded: the 3D view shows it at rest, no course
        _preset(page, "robi-components")
        page.wait_for_function("!document.getElementById('view3d').dataset.course")
        assert not page.errors
    finally:
        page.fill("#course-speed", "5")
        page.select_option("#course-name", "lane-change")
        _preset(page, "robi-components")


def test_the_optimal_panel_solves_a_lane_change_and_plays_it(page):
    pytest.importorskip("casadi")
    try:
        _preset(page, "Benchmark")
        solved = int(page.get_attribute("body", "data-optimal") or 0)
        page.select_option("#optimal-what", "lane-change")
        page.fill("#optimal-speed", "5")
        page.click("#optimal-solve")
        page.wait_for_selector(f"body[data-optimal='{solved + 1}']", timeout=120_000)
        said = page.inner_text("#optimal-out")
        assert said.startswith("solved in") and "least effort 0.865" in said
        assert page.get_attribute("#optimal-out", "data-success") == "true"
        assert page.locator("#optimal-plot .uplot").count() == 1
        assert page.locator("#optimal-torque-plot .uplot").count() == 1
        assert page.evaluate("document.getElementById('optimal-plot').view.nodes") == 61
        assert int(page.get_attribute("#view3d", "data-course") or 0) == 61  # its track
        assert page.inner_text("#outcome").startswith("Optimal manoeuvre: solved")
        page.fill("#optimal-speed", "fast")
        page.click("#optimal-solve")
        _says(page, "optimal-out", "speed")
        assert not page.errors
    finally:
        page.fill("#optimal-speed", "5")
        _preset(page, "robi-components")


def test_a_deleted_run_is_drawn_no_more(page):
    """Deleting the run shown takes it out of the plots and the 3D view and says so (it stayed
    plotted, gone from the list and the API, still in the curves: issue 32)."""
    n = int(page.get_attribute("body", "data-plotted") or 0)
    deleted = int(page.get_attribute("body", "data-deleted") or 0)
    page.fill("#run-name", "to delete")
    _run(page, n + 1)
    assert page.get_attribute("#plot-grid", "data-panels")
    button = page.locator("#runs li.active button")
    button.click()  # it asks first: nothing is deleted yet
    assert button.inner_text() == "delete?" and page.locator("#runs li.active").count() == 1
    assert page.get_attribute("body", "data-deleted") in (None, str(deleted))
    button.click()
    page.wait_for_selector(f"body[data-deleted='{deleted + 1}']", timeout=20_000)
    assert page.get_attribute("#plot-grid", "data-panels") == ""
    assert page.inner_text("#outcome") == "to delete: deleted."
    assert page.evaluate("window.robi.view.time.length") == 1  # the bicycle at rest
    assert page.locator("#runs li.active").count() == 0
    assert not page.errors


def test_enter_in_a_run_field_runs(page):
    n = int(page.get_attribute("body", "data-plotted") or 0)
    ended = int(page.get_attribute("body", "data-ended") or 0)
    page.fill("#run-name", "by enter")
    page.press("#run-name", "Enter")
    page.wait_for_selector(f"body[data-plotted='{n + 1}']", timeout=120_000)
    page.wait_for_selector(f"body[data-ended='{ended + 1}']", timeout=120_000)
    assert page.locator("#runs li.active .name").inner_text().startswith("by enter")


def test_refused_run_fields_are_named_beside_run(page):
    """Bad run fields: said beside each and listed beside Run by their labels, each a link to
    its field (the box beside Run stayed empty: issue 32)."""
    start = page.locator("#start-value")
    t_end = page.locator("[data-run='solver.t_end']")
    good = (start.input_value(), t_end.input_value())
    try:
        start.fill("4O")
        t_end.fill("ten")
        page.click("#run")
        _says(page, "run-error", "Not run: 2 fields", timeout=20_000)
        said = page.inner_text("#run-error")
        assert "t_end / s" in said and "/ (" in said  # the labels, with their units
        page.click("#run-error a[data-field='solver.t_end']")
        assert page.evaluate("document.activeElement.dataset.run") == "solver.t_end"
    finally:
        start.fill(good[0])
        t_end.fill(good[1])


def test_a_lost_server_and_a_health_problem_are_said_on_a_banner(page):
    """"TypeError: Failed to fetch", then a stale note asking to fix red fields where none was
    red; a full disk (/api/health's problem) was not shown at all (issue 32, item 7)."""
    banner = page.locator("#banner")
    assert banner.is_hidden()
    field = page.locator("input[data-path='geometry.wheel_radius']")
    good = field.input_value()
    page.route("**/api/**", lambda route: route.abort())
    try:
        field.fill(str(float(good) + 0.01))
        banner.wait_for(state="visible", timeout=10_000)
        assert "cannot be reached" in banner.inner_text()
        assert page.locator("#stale-note").is_hidden()  # the bicycle is not invalid for it
        assert "Failed to fetch" not in page.inner_text("#bicycle-error")
    finally:
        page.unroute("**/api/**")
        field.fill(good)
    banner.wait_for(state="hidden", timeout=10_000)  # the health check finds it back
    problem = "the server's disk has 1.0 MiB free (at least 2 MiB are needed to save runs)"
    said = json.dumps({"ok": False, "problem": problem, "repairs": [], "runs": 0,
                       "cached_bytes": 0})
    page.route("**/api/health", lambda route: route.fulfill(
        status=200, content_type="application/json", body=said))
    try:
        page.evaluate("window.robi.checkHealth()")
        banner.wait_for(state="visible", timeout=10_000)
        assert problem in banner.inner_text()
    finally:
        page.unroute("**/api/health")
    page.evaluate("window.robi.checkHealth()")
    banner.wait_for(state="hidden", timeout=10_000)


def test_a_loaded_file_names_itself_in_the_preset_box(page, tmp_path):
    """After Load TOML the preset box kept the old preset's name (issue 32, item 8)."""
    import robi

    path = tmp_path / "my-bike.toml"
    path.write_text(robi.load("thesis-2006").to_toml())
    page.set_input_files("#load-toml", str(path))
    page.wait_for_function("document.getElementById('preset').selectedOptions[0].text"
                           " === 'file: my-bike.toml'", timeout=20_000)
    _preset(page, "robi-components")
    assert page.locator("#preset option[data-source]").count() == 0


def test_angles_are_plotted_in_degrees_in_the_fields_words(page):
    """Angles were entered in degrees but plotted in radians; legends said lean_rate and
    kinetic_energy; an energy axis showed "550.904" at two ticks (issue 32, items 6 and 10)."""
    n = int(page.get_attribute("body", "data-plotted") or 0)
    lean0 = page.locator("[data-run='initial.lean0']")
    lean0.fill("5")
    try:
        _run(page, n + 1)
    finally:
        lean0.fill("0")
    panels = page.get_attribute("#plot-grid", "data-panels").split("|")
    assert "lean / °" in panels and "lean and steer rates / °/s" in panels
    assert "wheel rate ω / rad/s" in panels  # as ω0 is entered
    drawn = page.evaluate("(g => [g.plots[0].data[1][0], g.traces[0].y[0], g.traces[0].scale])"
                          "(document.getElementById('plot-grid'))")
    assert drawn[1] == pytest.approx(math.radians(5), abs=1e-12)  # the data: radians
    assert drawn[0] == pytest.approx(5.0, abs=1e-9) and drawn[2] == pytest.approx(180 / math.pi)
    words = page.evaluate("document.getElementById('plot-grid').traces.map(t => t.meta)")
    assert not [w for w in words if "_" in w], words
    assert "lean rate" in words and "kinetic rear part" in words, words
    ticks = page.evaluate("document.getElementById('plot-grid').plots.map(p => p.axes[1]._values)")
    assert all(len(set(t)) == len(t) for t in ticks if t), ticks
    page.select_option("#angle-unit", "rad")
    try:
        page.wait_for_function("document.getElementById('plot-grid').dataset.panels"
                               ".includes('lean / rad')", timeout=10_000)
        assert page.evaluate("document.getElementById('plot-grid').plots[0].data[1][0]") == \
            pytest.approx(math.radians(5), abs=1e-12)
    finally:
        page.select_option("#angle-unit", "deg")
    page.wait_for_function("document.getElementById('plot-grid').dataset.panels"
                           ".includes('lean / °')", timeout=10_000)


def test_overlaid_runs_keep_their_colours(page):
    """A run's colour followed its place in the overlay: unticking one recoloured the others
    (issue 32, item 9)."""
    for k in range(3):
        n = int(page.get_attribute("body", "data-plotted") or 0)
        page.fill("#run-name", f"colour {k}")
        _run(page, n + 1)
    rows = page.locator("#runs li")
    ids = [rows.nth(k).get_attribute("data-id") for k in range(3)]  # newest first: 2, 1, 0
    for k in (1, 2):
        n = int(page.get_attribute("body", "data-plotted"))
        rows.nth(k).locator("input[type=checkbox]").check()
        page.wait_for_selector(f"body[data-plotted='{n + 1}']", timeout=20_000)

    def colours() -> dict:
        return page.evaluate("Object.fromEntries([...document.querySelectorAll('#runs li')]"
                             ".map(li => [li.dataset.id, li.dataset.colour]))")

    before = colours()
    assert len({before[i] for i in ids}) == 3 and all(before[i] for i in ids)
    n = int(page.get_attribute("body", "data-plotted"))
    page.locator(f"#runs li[data-id='{ids[1]}'] input[type=checkbox]").uncheck()
    page.wait_for_selector(f"body[data-plotted='{n + 1}']", timeout=20_000)
    after = colours()
    assert after[ids[0]] == before[ids[0]] and after[ids[2]] == before[ids[2]]
    key = page.evaluate("[...document.querySelectorAll('#run-key .run-key')]"
                        ".map(k => k.style.color)")
    assert len(key) == 2
    full = page.locator(f"#runs li[data-id='{ids[2]}'] .name").get_attribute("title")
    assert full.startswith("colour 0\n")  # the whole name on hover
    page.locator(f"#runs li[data-id='{ids[2]}'] input[type=checkbox]").uncheck()


def test_opening_a_stored_run_puts_its_bicycle_and_settings_back(page):
    """Opening a stored run plotted it but the outcome said "No run yet" and the form kept
    whatever it showed (issue 32, item 8)."""
    _preset(page, "thesis-2006")
    radius = page.locator("input[data-path='geometry.wheel_radius']").input_value()
    fields = {"[data-run='initial.lean0']": "7", "[data-run='solver.t_end']": "2",
              "[data-run='torques.steer']": "0.5*sin(t)", "#run-name": "to open again"}
    for sel, value in fields.items():
        page.fill(sel, value)
    n = int(page.get_attribute("body", "data-plotted") or 0)
    _run(page, n + 1)
    run_id = page.locator("#runs li.active").get_attribute("data-id")
    # something else in the form meanwhile
    _preset(page, "robi-components")
    for sel in list(fields)[:3]:
        page.fill(sel, "0")
    page.fill("[data-run='solver.t_end']", "10")
    page.locator(f"#runs li[data-id='{run_id}'] .name").click()
    page.wait_for_selector(f"body[data-opened='{run_id}']", timeout=20_000)
    assert page.locator("[data-run='initial.lean0']").input_value() == "7"
    assert page.locator("[data-run='solver.t_end']").input_value() == "2"
    assert page.locator("[data-run='torques.steer']").input_value() == "0.5*sin(t)"
    assert page.locator("input[data-path='geometry.wheel_radius']").input_value() == radius
    assert page.evaluate("document.getElementById('preset').selectedOptions[0].text") == \
        "run: to open again"
    assert page.inner_text("#outcome").startswith("to open again: done.")
    page.fill("[data-run='initial.lean0']", "0")
    page.fill("[data-run='torques.steer']", "0")
    page.fill("[data-run='solver.t_end']", "10")
    page.fill("#run-name", "")
    _preset(page, "robi-components")


def test_a_reload_keeps_the_work_and_a_workspace_file_restores_it(page, server, tmp_path):
    """A reload reset preset, model and fields; no workspace could be saved (issue 32, item 8)."""
    context = page.context.browser.new_context(viewport={"width": 1500, "height": 1100},
                                               accept_downloads=True)  # its own storage
    try:
        pg = context.new_page()
        pg.errors = []
        pg.on("pageerror", lambda e: pg.errors.append(str(e)))
        pg.goto(server)
        pg.wait_for_selector("body[data-ready='1']", timeout=60_000)
        _preset(pg, "thesis-2006")
        pg.select_option("#model", "whipple")
        pg.fill("[data-run='initial.lean0']", "3")
        pg.fill("input[data-path='geometry.wheel_radius']", "0.41")
        pg.wait_for_timeout(600)  # kept 0.3 s after the last change
        pg.reload()
        pg.wait_for_selector("body[data-ready='1']", timeout=60_000)
        assert pg.locator("#model").input_value() == "whipple"
        assert pg.locator("[data-run='initial.lean0']").input_value() == "3"
        assert pg.locator("input[data-path='geometry.wheel_radius']").input_value() == "0.41"
        assert pg.locator("#preset").input_value() == "thesis-2006"
        with pg.expect_download() as saved:
            pg.click("#save-workspace")
        path = tmp_path / "ws.json"
        saved.value.save_as(path)
        _preset(pg, "robi-components")
        pg.select_option("#model", "robi")
        pg.fill("[data-run='initial.lean0']", "0")
        pg.set_input_files("#load-workspace", str(path))
        pg.wait_for_function("document.querySelector(\"input[data-path='geometry.wheel_radius']\")"
                             ".value === '0.41'", timeout=20_000)
        assert pg.locator("#model").input_value() == "whipple"
        assert pg.locator("[data-run='initial.lean0']").input_value() == "3"
        bad = tmp_path / "bad.json"
        bad.write_text('{"hello": 1}')
        pg.set_input_files("#load-workspace", str(bad))
        pg.wait_for_function("document.getElementById('bicycle-error').innerText"
                             ".includes('not a ROBI workspace')", timeout=10_000)
        assert not pg.errors
    finally:
        context.close()


def test_a_fresh_install_says_it_compiles_and_its_first_run_is_not_cut_short(page, tmp_path):
    """An empty compile cache: the first run showed "running 0 %" for 37 s with no word of
    compiling, and the first Whipple run ended "cancelled … ran longer than the 60 s wall-time
    limit" (the compilation counted against it). The server's limit is 5 s here, far less than
    the compilation takes (issue 32, item 1)."""
    import os
    import socket
    import subprocess
    import sys

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    launch = ("from robi.interfaces.web import schemas\n"
              "schemas.LIMITS['run_wall_s'] = 5.0\n"
              "import uvicorn\n"
              "from robi.interfaces.web.app import create_app\n"
              f"uvicorn.run(create_app({str(tmp_path / 'data')!r}, warm_up=True), "
              f"host='127.0.0.1', port={port}, log_level='warning')\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "empty-cache")}
    server = subprocess.Popen([sys.executable, "-c", launch], env=env)
    context = page.context.browser.new_context(viewport={"width": 1400, "height": 900})
    try:
        pg = context.new_page()
        for _ in range(600):
            try:
                pg.goto(f"http://127.0.0.1:{port}/")
                break
            except Exception:  # noqa: BLE001 - not listening yet
                time.sleep(0.1)
        pg.wait_for_selector("body[data-ready='1']", timeout=120_000)
        banner = pg.locator("#banner")
        banner.wait_for(state="visible", timeout=30_000)
        said = banner.inner_text()
        assert "compiling ROBI's numerical code for this machine (once per version)" in said
        assert " of 9" in said, said
        pg.select_option("#model", "whipple")
        pg.click("#run")
        pg.wait_for_function("document.getElementById('run-status').innerText"
                             ".startsWith('waiting: the server is compiling')", timeout=60_000)
        pg.wait_for_selector("body[data-ended='1']", timeout=600_000)
        outcome = pg.inner_text("#outcome")
        assert ": done." in outcome and "wall-time" not in outcome, outcome
        banner.wait_for(state="hidden", timeout=600_000)  # everything compiled
    finally:
        context.close()
        server.terminate()
        server.wait(30)


def test_the_design_says_what_a_run_does_not_what_the_continuous_loop_does(page):
    """"Stable" for a loop that falls: the continuous loop's eigenvalues, for a controller
    sampled too slowly or whose region of attraction is a fraction of a degree (issue 32,
    item 3). The verdict is the sampled loop's and the nonlinear model's."""
    _preset(page, "robi-components")
    period = page.locator("[data-ctrl='period']")
    try:
        page.select_option("[data-ctrl='kind']", "lqr")
        page.select_option("#model", "whipple")
        page.fill("#start-value", "5")
        period.fill("0.1")
        page.evaluate("() => { const o = document.getElementById('design-out'); "
                      "delete o.dataset.stable; o.textContent = ''; }")
        page.click("#design")
        page.wait_for_selector("#design-out[data-stable='false']", timeout=30_000)
        said = page.inner_text("#design-out .verdict")
        assert said.startswith("NOT stable as run: sampled every 100 ms")
        assert "continuous loop's eigenvalues all have negative real parts" in said
        assert page.locator("#design-out .verdict.bad").count() == 1
        period.fill("0.002")
        page.click("#design")
        page.wait_for_selector("#design-out[data-stable='true']", timeout=30_000)
        said = page.inner_text("#design-out .verdict")
        assert said.startswith("Stable only for starts below ") and "° of lean" in said
        width = page.evaluate("(e => [e.scrollWidth, e.clientWidth])"
                              "(document.getElementById('design-out'))")
        assert width[0] <= width[1] + 1  # nothing wider than its box (the K table scrolls)
    finally:
        period.fill("0.002")
        page.select_option("[data-ctrl='kind']", "none")
        page.select_option("#model", "robi")


def test_the_steer_limit_is_a_field_where_the_model_has_one(page):
    """The Whipple run stopped on steer_limit, which the GUI did not show (issue 32, item 3)."""
    field = page.locator("#steer-limit-field")
    page.select_option("#model", "robi")
    assert field.is_hidden()
    page.select_option("#model", "whipple")
    try:
        assert field.is_visible()
        assert float(field.locator("input").input_value()) == pytest.approx(80.2141, abs=1e-3)
        field.locator("input").fill("20")
        page.fill("#start-value", "2")
        page.fill("[data-run='initial.lean0']", "3")
        n = int(page.get_attribute("body", "data-plotted") or 0)
        _run(page, n + 1)
        assert "the steer reached 20° (the steer limit)" in page.inner_text("#outcome")
    finally:
        field.locator("input").fill("80.2141")
        page.fill("[data-run='initial.lean0']", "0")
        page.fill("#start-value", "5")
        page.select_option("#model", "robi")


def test_a_links_only_bicycle_says_its_masses_move_with_the_geometry(page):
    """The wheelbase's tooltip said "no effect on the dynamics" while an edit moved the rear
    COM of a links-only bicycle from 0.293 to 0.573 m; no trail or head angle was shown (issue
    32, item 5). Decided: a link's mass stays in its own frame; the page says so."""
    _preset(page, "Benchmark")
    readout = page.locator("#geometry-readout")
    _says(page, "geometry-readout", "72.00°", "includes", timeout=20_000)  # its properties are in
    said = readout.inner_text()
    assert "trail c = 0.0800 m, head angle 72.00°" in said  # Meijaard et al. 2007: c, λ
    assert "stay in the link's own frame" in said
    tip = page.locator("input[data-path='geometry.wheelbase']").locator(
        "xpath=preceding-sibling::span[1]").get_attribute("title")
    assert "no effect" not in tip and "move with it" in tip
    com = page.locator("#links tbody tr").first.locator("td").nth(2).inner_text()
    wheelbase = page.locator("input[data-path='geometry.wheelbase']")
    good = wheelbase.input_value()
    try:
        wheelbase.fill("1.3")
        page.wait_for_function(f"document.querySelector('#links tbody tr td:nth-child(3)')"
                               f".innerText !== {com!r}", timeout=20_000)
        assert "trail c = 0.0800 m" in readout.inner_text()  # the trail is not the wheelbase's
    finally:
        wheelbase.fill(good)
    _preset(page, "robi-components")
    page.wait_for_function("!document.getElementById('geometry-readout').innerText"
                           ".includes('own frame')", timeout=20_000)


def test_mode_names_stand_beside_the_points_and_say_when_they_are_off_the_chart(page):
    """The "weave" label overlapped ROBI's points; "castering" pointed at a branch off the
    chart (issue 32, item 10)."""
    _preset(page, "Benchmark")
    _stability_shown(page)
    placed = json.loads(page.get_attribute("#sweep-plot [data-mode-labels]", "data-mode-labels"))
    names = [p["name"] for p in placed]
    assert {"weave", "capsize", "castering"} <= set(names)
    assert all(p["x"] > p["right"] for p in placed)  # in the margin, right of every point
    ys = [p["y"] for p in placed]
    assert all(b - a >= 11.5 for a, b in zip(ys, ys[1:], strict=False))  # none on another
    castering = next(p for p in placed if p["name"] == "castering")
    assert castering["off"] == "below" and castering["text"].startswith("castering ↓ -")
    _preset(page, "robi-components")


def test_on_a_phone_the_outcome_is_in_sight_after_run(page, server):
    """On a phone the outcome line was 2,000 px below the sticky Run bar (issue 32, item 9):
    the bar itself says how the run ended."""
    context = page.context.browser.new_context(viewport={"width": 390, "height": 844})
    try:
        pg = context.new_page()
        pg.goto(server)
        pg.wait_for_selector("body[data-ready='1']", timeout=60_000)
        pg.fill("[data-run='solver.t_end']", "1")
        pg.locator("#run").scroll_into_view_if_needed()
        pg.click("#run")
        pg.wait_for_selector("body[data-ended='1']", timeout=120_000)
        box = pg.evaluate("(r => [r.top, r.bottom])(document.getElementById('run-status')"
                          ".getBoundingClientRect())")
        assert 0 <= box[0] and box[1] <= 844, box  # in the viewport, in the sticky bar
        assert pg.inner_text("#run-status").startswith("done: The run reached the end")
        width = pg.evaluate("[document.documentElement.scrollWidth, innerWidth]")
        assert width[0] <= width[1]  # nothing wider than the phone
    finally:
        context.close()
