"""The command line's own cost: wall time of whole ``robi`` processes, as a user starts them.

Side by side, median of 7 each (after one warm-up), in rounds that run each command once in
turn (the machine's speed drifts; ratios are of commands timed together):

- ``robi --help`` and ``robi --version`` (target ≤ 0.3 s);
- ``robi simulate --omega0 60 -o run.nc`` (a 10 s thesis run, its NetCDF and PNG) against the
  bare script a user could write instead: import numpy and matplotlib and save a PNG of one line
  (target ≤ 1.5× the bare script); also with the figure drawn in the process itself
  (``ROBI_NO_FORK=1``), as before the forked helper;
- ``robi study`` and ``robi control`` with their defaults, against one ``robi simulate``
  (targets: study ≤ 2.5× simulate; control ≤ 8 s).

Run: ``.venv/bin/python benchmarks/bench_cli.py [--quick]`` (``--quick``: 3 of each, no study
or control). With ``ROBI_BEFORE=/other/checkout/src`` every command is also timed on that source
tree in the same run (an earlier commit: before and after on the same machine, at the same time).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROBI = str(Path(sys.executable).with_name("robi"))
BARE = """
import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
fig, ax = plt.subplots()
t = np.linspace(0, 10, 1001)
ax.plot(t, np.sin(t))
fig.savefig("bare.png")
"""


def _user_env(**extra: str) -> dict[str, str]:
    """This environment as a user's Python has it: bytecode written (and read) by the warm-up.

    Where ``PYTHONDONTWRITEBYTECODE`` is set (as on our build machines), ROBI's own ~40 modules
    of a command would otherwise be compiled from source at every start, which no installed
    package (compiled by pip at install) or ordinary checkout does; numpy and matplotlib, the
    bare script's, are compiled already.
    """
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, **extra}


def _once(cmd: list[str], env: dict | None = None, cwd: str | None = None) -> float:
    """Wall time (s) of one run of ``cmd``."""
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env or _user_env(), cwd=cwd)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd}: {proc.stderr[-2000:]}")
    return wall


def _time(cmd: list[str], n: int, env: dict | None = None, cwd: str | None = None) -> float:
    """Median wall time (s) of ``n`` runs after one warm-up."""
    return _interleaved({"": (cmd, env, cwd)}, n)[""]


def _interleaved(cmds: dict[str, tuple], n: int) -> dict[str, float]:
    """Median wall time (s) of each command over ``n`` rounds, after a warm-up round.

    Each round runs every command once, in turn: this machine's speed drifts over seconds
    to minutes, and a ratio of commands timed minutes apart measures the drift.
    """
    runs: dict[str, list[float]] = {name: [] for name in cmds}
    for k in range(n + 1):
        for name, (cmd, env, cwd) in cmds.items():
            wall = _once(cmd, env, cwd)
            if k:
                runs[name].append(wall)
    return {name: statistics.median(walls) for name, walls in runs.items()}


def main() -> None:
    quick = "--quick" in sys.argv
    n = 3 if quick else 7
    before = os.environ.get("ROBI_BEFORE")
    if before:
        _compare(before, n, quick)
        return
    folder = tempfile.mkdtemp(prefix="robi-bench-cli-")
    sim_cmd = [ROBI, "simulate", "--omega0", "60", "-o", "run.nc"]
    got = _interleaved({
        "bare": ([sys.executable, "-c", BARE], None, folder),
        "robi --help": ([ROBI, "--help"], None, None),
        "robi --version": ([ROBI, "--version"], None, None),
        "sim": (sim_cmd, None, folder),
        "in process": (sim_cmd, _user_env(ROBI_NO_FORK="1"), folder)}, n)
    bare, sim, in_process = got["bare"], got["sim"], got["in process"]
    print(f"bare numpy + matplotlib PNG script        {bare:6.2f} s")
    for name in ("robi --help", "robi --version"):
        print(f"{name:<42s}{got[name]:6.2f} s   (target ≤ 0.30 s)")
    print(f"{'robi simulate (NetCDF + PNG)':<42s}{sim:6.2f} s   {sim / bare:4.2f}× bare "
          "(target ≤ 1.5×)")
    print(f"{'  … figure drawn in the process':<42s}{in_process:6.2f} s   "
          f"{in_process / bare:4.2f}× bare")
    if quick:
        return
    got = _interleaved({"study": ([ROBI, "study", "--out", "study"], None, folder),
                        "sim": (sim_cmd, None, folder)}, 3)
    control = _time([ROBI, "control", "--out", "control"], 1, cwd=folder)
    print(f"{'robi study':<42s}{got['study']:6.2f} s   {got['study'] / got['sim']:4.2f}× "
          "simulate timed beside it (target ≤ 2.5×)")
    print(f"{'robi control':<42s}{control:6.2f} s   (target ≤ 8 s)")


def _compare(before: str, n: int, quick: bool) -> None:
    """Each command on the earlier tree and on this one, alternately, in one run."""
    folder = tempfile.mkdtemp(prefix="robi-bench-cli-")
    old = _user_env(PYTHONPATH=before)
    cmds = [("robi --help", [ROBI, "--help"]),
            ("robi simulate (NetCDF + PNG)", [ROBI, "simulate", "--omega0", "60", "-o",
                                              "run.nc"])]
    if not quick:
        cmds += [("robi study", [ROBI, "study", "--out", "study"]),
                 ("robi control", [ROBI, "control", "--out", "control"])]
    print(f"{'':<36}{'before':>8}{'after':>8}  after/before  after/bare")
    for name, cmd in cmds:
        k = 1 if "control" in name else 3 if "study" in name else n
        got = _interleaved({"bare": ([sys.executable, "-c", BARE], None, folder),
                            "was": (cmd, old, folder), "now": (cmd, None, folder)}, k)
        was, now = got["was"], got["now"]
        print(f"{name:<36}{was:7.2f}s{now:7.2f}s  {now / was:11.2f}  {now / got['bare']:9.2f}")


if __name__ == "__main__":
    main()
