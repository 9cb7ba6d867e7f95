"""The core needs no web server, no Dask and no sympy (robi[web], robi[sweep], robi[codegen]):
with those packages hidden, a library user still loads bicycles, runs both models, designs a
controller and studies; the commands that need an extra say which one, exit 2, no traceback."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import robi

ROOT = Path(robi.__file__).parents[2]
HIDE = textwrap.dedent('''
    import sys
    # as if not installed: import raises ImportError, importlib.util.find_spec gives None
    for name in ("fastapi", "uvicorn", "starlette", "dask", "distributed", "sympy"):
        sys.modules[name] = None
''')


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", HIDE + textwrap.dedent(code)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_the_core_runs_without_the_extras():
    done = _python('''
        import robi
        from robi.control import lqr
        from robi.simulation import simulate
        from robi.study.thesis import run_study  # the study needs no extra either
        bike = robi.load("thesis-2006")
        run = robi.simulate(robi.RobiModel(bike), 1.0, 40.0, method="DOP853")
        whipple = robi.model_of(bike, "whipple")
        held = simulate(whipple, 2.0, 2.5, lean0=0.1, controller=lqr(whipple, 2.5))
        assert run.attrs["status"] == 0 and held.attrs["status"] == 0
        assert all(sys.modules[n] is None for n in ("fastapi", "dask", "sympy"))  # none loaded
        print("ok")
    ''')
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


def test_serving_without_the_web_extra_says_which_extra():
    done = _python('''
        sys.argv = ["robi", "serve", "--port", "8765"]
        from robi.interfaces.cli import main
        main()
    ''')
    assert done.returncode == 2, done.stderr
    assert "pip install 'robi[web]'" in done.stderr + done.stdout
    assert "Traceback" not in done.stderr
