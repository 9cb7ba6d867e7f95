"""Long polls and large answers never starve the quick routes (issue 33, finding 6).

200 concurrent ``data?wait=2`` polls raised ``/api/health``'s p99 from 104 ms to 3.0 s, and a
poll was dropped: every thread of the pool was making a run's data (and the app's gzip
compressed it on the event loop), so the health and list routes waited for a thread. Here the
thread pool is made small so that each bound shows; each test failed before its fix. The
latencies themselves are measured in ``benchmarks/bench_load.py``.
"""

from __future__ import annotations

import asyncio
import gzip
import tempfile
import threading
import time

import anyio.to_thread
import pytest
from fastapi.testclient import TestClient

from robi.interfaces.web.app import create_app
from robi.interfaces.web.routes import _common

BASE = "http://127.0.0.1"
QUICK = {"solver": {"t_end": 0.5}, "initial": {"omega0": 40.0}}


@pytest.fixture()
def client():
    with TestClient(create_app(tempfile.mkdtemp(prefix="robi-load-")), base_url=BASE) as c:
        yield c


def _finished_run(c: TestClient) -> str:
    bike = c.get("/api/presets/thesis-2006").json()
    run_id = c.post("/api/runs", json={"bicycle": bike, **QUICK}).json()["id"]
    while c.get(f"/api/runs/{run_id}?wait=1").json()["status"] in ("queued", "running"):
        pass
    return run_id


def _threads(c: TestClient, n: int) -> None:
    """Make the app's thread pool ``n`` threads (anyio's default limiter, on its loop)."""
    async def set_tokens() -> None:
        anyio.to_thread.current_default_thread_limiter().total_tokens = n

    c.portal.call(set_tokens)


def test_health_answers_while_every_thread_is_busy(client):
    """A sync health route waited for a thread like any other."""
    release = threading.Event()

    def blocks() -> dict:
        release.wait(30)
        return {}

    client.app.add_api_route("/api/blocks", blocks, methods=["GET"])
    client.app.router.routes.insert(0, client.app.router.routes.pop())
    _threads(client, 1)
    blocker = threading.Thread(target=client.get, args=("/api/blocks",))
    blocker.start()
    time.sleep(0.3)  # the one thread is held
    answered: list = []
    health = threading.Thread(target=lambda: answered.append(client.get("/api/health")))
    health.start()
    health.join(5)
    in_time = list(answered)  # before the thread is let go
    release.set()
    blocker.join(30)
    health.join(30)
    assert in_time and in_time[0].status_code == 200 and in_time[0].json()["ok"], \
        "health waited for a thread"


def test_large_answers_leave_threads_for_the_list_route(client, monkeypatch):
    """Data answers took every thread; now at most answers_at_once of them hold one."""
    run_id = _finished_run(client)
    made = _common.Serving.compute
    inside, most = [0], [0]
    lock = threading.Lock()

    def slow(fn):
        def wrapped(*args):
            with lock:
                inside[0] += 1
                most[0] = max(most[0], inside[0])
            time.sleep(0.5)
            try:
                return fn(*args)
            finally:
                with lock:
                    inside[0] -= 1
        return wrapped

    async def compute(self, fn, *args):
        return await made(self, slow(fn), *args)

    monkeypatch.setattr(_common.Serving, "compute", compute)
    serving = client.app.state.serving
    _threads(client, serving.heavy + 1)
    polls = [threading.Thread(target=client.get, args=(f"/api/runs/{run_id}/data",))
             for _ in range(3 * serving.heavy)]
    for p in polls:
        p.start()
    time.sleep(0.2)
    t = time.monotonic()
    listed = client.get("/api/runs")  # a sync route: needs a thread
    waited = time.monotonic() - t
    for p in polls:
        p.join(60)
    assert listed.status_code == 200 and most[0] <= serving.heavy
    assert waited < 0.45, f"the list waited {waited:.2f} s behind the data answers"


def test_long_polls_past_the_bound_are_answered_at_once():
    class Jobs:  # a run that never ends
        def when_ended(self, run_id, wake) -> bool:
            return True

        def forget_waiter(self, run_id, wake) -> None:
            pass

    async def polls() -> list[float]:
        serving = _common.Serving(heavy=2, waiters=3)

        async def one() -> float:
            t = time.monotonic()
            await _common.until(Jobs(), serving, Jobs().when_ended, "r", 1.0)
            return time.monotonic() - t

        waits = await asyncio.gather(*(one() for _ in range(5)))
        assert serving.waiting == 0  # every waiter counted out
        return sorted(waits)

    waits = asyncio.run(polls())
    assert waits[1] < 0.2 and waits[2] >= 0.9  # two answered at once, three waited their 1 s


def test_large_answers_are_compressed_off_the_event_loop(client, monkeypatch):
    """The gzip middleware compressed a run's 20 MB data on the event loop."""
    from robi.interfaces.web.routes import runs

    run_id = _finished_run(client)
    calls: list[tuple[bool, bool]] = []
    real = runs.json_answer

    def spy(content, gzip: bool = False):
        try:
            asyncio.get_running_loop()
            on_loop = True
        except RuntimeError:
            on_loop = False
        calls.append((gzip, on_loop))
        return real(content, gzip)

    monkeypatch.setattr(runs, "json_answer", spy)
    with client.stream("GET", f"/api/runs/{run_id}/data",
                       headers={"Accept-Encoding": "gzip"}) as s:
        assert s.headers["content-encoding"] == "gzip"
        body = b"".join(s.iter_raw())
    plain = client.get(f"/api/runs/{run_id}/data", headers={"Accept-Encoding": "identity"})
    assert "content-encoding" not in plain.headers
    assert gzip.decompress(body) == plain.content  # compressed once, and whole
    assert calls == [(True, False), (False, False)]  # by the route, on a worker thread


def test_the_server_keeps_idle_connections_longer_than_the_page_polls(monkeypatch, tmp_path):
    """uvicorn's 5 s default closed idle connections while clients sent on them: dropped polls."""
    import uvicorn
    from typer.testing import CliRunner

    from robi.interfaces.cli.app import app

    seen: dict = {}
    monkeypatch.setattr(uvicorn, "run", lambda app_, **kw: seen.update(kw))
    result = CliRunner().invoke(app, ["serve", "--data-dir", str(tmp_path / "d")])
    assert result.exit_code == 0, result.output
    assert seen["host"] == "127.0.0.1" and seen.get("timeout_keep_alive", 5) >= 30
