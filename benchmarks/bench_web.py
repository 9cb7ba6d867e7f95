"""The web GUI under load, on loopback: ``robi serve`` in a subprocess.

1. Request to plotted page: headless Chromium (Debian's, through Playwright) clicks Run on a
   10 s simulation of robi-components at ω0 = 40 rad/s; the page records the time from the click
   to the plots drawn (``body[data-run-ms]``). Median of 9 after one warm-up; target ≤ 300 ms.
2. 20 concurrent simulation requests (threads with httpx): each submits a 10 s run, long-polls
   it to the end and fetches its data. All must succeed.
3. Issue 12's page figures: the bytes of every response of the first load on the wire
   (compressed), navigation to ``body[data-ready]`` (median of 5 fresh pages: the page's own
   clock, ``body[data-ready-ms]``, and as Playwright sees it, which waits for the page's main
   thread; and when that thread is next free, the end of the last long task, > 50 ms, of the
   first 6 s, from a ``PerformanceObserver``), click to plotted
   page for the thesis-2006 run of 10 s at ω0 = 100 rad/s (median of 9), and the PNG download
   of a run (the first of each of five runs, median).
No peer serves this (BicycleParameters' Dash app shows linear eigenvalues only), so the figures
are printed against the issue's targets, beside this machine's speed at the time: the bare numpy +
matplotlib PNG script of ``bench_cli.py`` (0.63-0.76 s when the targets were set; this 2-core
machine has since measured from 0.6 s to 1.4 s for it on the same day).
Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_web.py``; ``ROBI_SRC=/other/src``
serves that tree (an older commit, its front end built there) to compare.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

import httpx

from timing import serve

#: every long task (> 50 ms of the main thread) of a page, as [start, duration] ms
LONG_TASKS = ("window.__longTasks = []; new PerformanceObserver(l => { for (const e of "
              "l.getEntries()) window.__longTasks.push([e.startTime, e.duration]); })"
              ".observe({type: 'longtask', buffered: true});")

ARGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def _one(url: str, bike: dict) -> tuple[bool, float]:
    t0 = time.perf_counter()
    with httpx.Client(base_url=url, timeout=60) as c:
        r = c.post("/api/runs", json={"bicycle": bike, "initial": {"omega0": 40.0}})
        if r.status_code != 202:
            return False, time.perf_counter() - t0
        run_id = r.json()["id"]
        while True:
            row = c.get(f"/api/runs/{run_id}", params={"wait": 1.0}).json()
            if row["status"] not in ("queued", "running"):
                break
        ok = row["status"] == "done" and c.get(f"/api/runs/{run_id}/data").status_code == 200
    return ok, time.perf_counter() - t0


def _click_to_plot(page, runs: int) -> tuple[list[float], list[float]]:
    """Click Run ``runs`` times; the page's click-to-plotted and click-to-3D times (ms).

    The first click is left out (warm-up). Each click waits for the previous run's 3D motion
    too, so it starts from a page at rest, as a user's would.
    """
    start = int(page.get_attribute("body", "data-plotted") or 0)
    times, scene = [], []
    for k in range(start + 1, start + runs + 1):
        page.click("#run")
        page.wait_for_selector(f"body[data-plotted='{k}']", timeout=60_000)
        page.wait_for_selector(f"body[data-scene='{k}']", timeout=60_000)
        if k > start + 1:
            times.append(float(page.get_attribute("body", "data-run-ms")))
            scene.append(float(page.get_attribute("body", "data-scene-ms")))
    return times, scene


def _page_figures(url: str, browser) -> None:
    """Issue 12's item 8: page weight, time to ready, click-to-plot, PNG (median of 9)."""
    readies, own, quiet = [], [], []  # five fresh pages (one load is too noisy to quote)
    for _ in range(5):
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.add_init_script(LONG_TASKS)
        urls: list[str] = []
        page.on("requestfinished", lambda r, urls=urls: urls.append(r.url))
        t0 = time.perf_counter()
        page.goto(url)
        page.wait_for_selector("body[data-ready='1']", timeout=60_000)
        readies.append(time.perf_counter() - t0)
        own.append(float(page.get_attribute("body", "data-ready-ms")) / 1e3)
        # the page's own analyses (eigenvalues, drawing) done: the next load finds the server
        # at rest, as a user's would
        page.wait_for_function("document.getElementById('sweep-status').innerText"
                               ".startsWith('Whipple')", timeout=60_000)
        page.wait_for_function("document.getElementById('drawing').src.startsWith('data:')",
                               timeout=60_000)
        page.wait_for_timeout(max(0.0, 6000 - 1e3 * (time.perf_counter() - t0)))
        ends = page.evaluate("window.__longTasks.filter(t => t[0] < 6000).map(t => t[0] + t[1])")
        quiet.append(max([own[-1] * 1e3, *ends]) / 1e3)
        if len(readies) < 5:
            page.close()
    ready = statistics.median(readies)
    page.select_option("#preset", "thesis-2006")
    page.wait_for_selector("body[data-preset='thesis-2006']", timeout=20_000)
    page.fill("input[data-run='initial.omega0']", "100")
    times, scene = _click_to_plot(page, 10)
    pngs = []  # the first PNG of each of five runs, a second apart (as a user clicks them)
    for row in httpx.get(url + "/api/runs").json()[:5]:
        time.sleep(1.0)
        t1 = time.perf_counter()
        png = httpx.get(f"{url}/api/runs/{row['id']}/download/png", timeout=60)
        pngs.append(time.perf_counter() - t1)
        assert png.status_code == 200, png.text
    page.close()
    # the bytes on the wire: each response the page loaded, asked for as Chromium asks
    # (compressed), counted before decoding
    wire = []
    with httpx.Client(headers={"Accept-Encoding": "gzip, deflate, br"}, timeout=60) as c:
        for u in dict.fromkeys(urls):
            if u.startswith(url) and "/api/" not in u:
                r = c.get(u)
                wire.append(r.num_bytes_downloaded)
    print(f"  first load on the wire      {sum(wire) / 1e6:6.2f} MB in {len(wire)} files "
          "(target ≤ 1.5 MB)")
    print(f"  navigation to ready, median {statistics.median(own) * 1e3:6.0f} ms of 5 (page's "
          f"clock), range {min(own) * 1e3:.0f}–{max(own) * 1e3:.0f} ms (target ≤ 1000 ms)")
    print(f"    … as Playwright sees it   {ready * 1e3:6.0f} ms, range "
          f"{min(readies) * 1e3:.0f}–{max(readies) * 1e3:.0f} ms")
    print(f"    … main thread free again  {statistics.median(quiet) * 1e3:6.0f} ms, range "
          f"{min(quiet) * 1e3:.0f}–{max(quiet) * 1e3:.0f} ms (the end of the last long task)")
    print(f"  click to plot, thesis 100 rad/s, median {statistics.median(times):6.1f} ms, "
          f"range {min(times):.1f}–{max(times):.1f} ms (target ≤ 150 ms)")
    print(f"  click to the 3D motion in, median {statistics.median(scene):6.1f} ms")
    print(f"  PNG download, median of 5   {statistics.median(pngs) * 1e3:6.0f} ms, range "
          f"{min(pngs) * 1e3:.0f}–{max(pngs) * 1e3:.0f} ms, {len(png.content) / 1e3:.0f} kB "
          "(target ≤ 500 ms)")


def _yardstick() -> float:
    """This machine's speed now: the median of 5 runs of bench_cli's bare script (s)."""
    import subprocess
    import sys

    from bench_cli import BARE

    folder = tempfile.mkdtemp(prefix="robi-bench-web-bare-")
    times = []
    for _ in range(6):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", BARE], cwd=folder, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times[1:])


def main() -> None:
    print(f"machine yardstick: bench_cli's bare numpy + matplotlib script {_yardstick():.2f} s "
          "(0.63-0.76 s when the targets were set)")
    data = tempfile.mkdtemp(prefix="robi-bench-web-")
    env = dict(os.environ)
    if os.environ.get("ROBI_SRC"):  # serve another source tree (its front end built there)
        env["PYTHONPATH"] = os.environ["ROBI_SRC"]
    proc, url = serve(data, env)
    try:
        bike = httpx.get(url + "/api/presets/robi-components").json()
        _one(url, bike)  # warm-up: the compiled code loads from numba's cache
        print("web GUI (robi serve on loopback, robi-components, 10 s run at ω0 = 40 rad/s)")
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            page = browser.new_page(viewport={"width": 1500, "height": 1100})
            page.goto(url)
            page.wait_for_selector("body[data-ready='1']", timeout=60_000)
            times, _ = _click_to_plot(page, 10)
            page.close()
            _page_figures(url, browser)
            browser.close()
        print(f"  click to plotted page       median {statistics.median(times):6.1f} ms, "
              f"range {min(times):.1f}–{max(times):.1f} ms (target ≤ 300 ms)")
        t0 = time.perf_counter()
        with ThreadPoolExecutor(20) as pool:
            results = list(pool.map(lambda _: _one(url, bike), range(20)))
        wall = time.perf_counter() - t0
        lat = sorted(t for _, t in results)
        print(f"  20 concurrent runs          {sum(ok for ok, _ in results)}/20 succeeded in "
              f"{wall * 1e3:.0f} ms; latency median {statistics.median(lat) * 1e3:.0f} ms, "
              f"max {lat[-1] * 1e3:.0f} ms")
    finally:
        proc.terminate()
        proc.wait(10)


if __name__ == "__main__":
    main()
