"""The wheel: built from the sources, installed into a fresh venv, it serves the whole GUI.

What ``make dist`` does, in a temporary folder: ``python -m build`` (no isolation, so no
network) of a copy of the package, then ``pip install --no-deps --no-index`` of the wheel into
a new venv that borrows this venv's dependencies (a path file, so this checkout's own robi is
not seen), then ``robi --version`` and ``robi serve`` from that venv, far from the checkout.
"""

from __future__ import annotations

import shutil
import site
import socket
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import httpx
import pytest

pytestmark = pytest.mark.slow  # the whole file: `make check` leaves it out

ROOT = Path(__file__).resolve().parents[1]
STATIC = ROOT / "src" / "robi" / "interfaces" / "web" / "static"


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    if not (STATIC / "index.html").exists():
        pytest.skip("the front end is not built (make test builds it first)")
    work = tmp_path_factory.mktemp("dist")
    copy = work / "robi"
    shutil.copytree(ROOT / "src", copy / "src",
                    ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "*.nbi", "*.nbc"))
    for name in ("pyproject.toml", "README.md", "MANIFEST.in"):
        shutil.copy(ROOT / name, copy / name)
    proc = subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir",
                           str(work / "dist"), str(copy)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    wheels = list((work / "dist").glob("robi-*-py3-none-any.whl"))
    assert len(wheels) == 1 and list((work / "dist").glob("robi-*.tar.gz"))
    return wheels[0]


def test_the_wheel_holds_the_built_front_end_and_the_data(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "robi/interfaces/web/static/index.html" in names
    assets = {p.name for p in (STATIC / "assets").iterdir()}
    assert {f"robi/interfaces/web/static/assets/{a}" for a in assets} <= names
    assert {"robi/bicycle/presets/thesis-2006.toml", "robi/arm/_kernel.py"} <= names
    assert not any(n.startswith(("tests/", "web/", "benchmarks/")) for n in names)


def test_installed_from_the_wheel_robi_serves_the_gui(wheel, tmp_path):
    from robi._version import __version__

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                              "['purelib'])"], capture_output=True, text=True, check=True)
    # the dependencies from this venv (no network); robi itself only from the wheel
    (Path(purelib.stdout.strip()) / "borrowed.pth").write_text(
        "\n".join(site.getsitepackages()) + "\n", encoding="utf-8")
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
                    str(wheel)], check=True, timeout=300)
    robi = venv / "bin" / "robi"
    where = subprocess.run([str(py), "-c", "import robi; print(robi.__file__)"], cwd=tmp_path,
                           capture_output=True, text=True, check=True).stdout
    assert str(venv) in where and str(ROOT) not in where
    out = subprocess.run([str(robi), "--version"], capture_output=True, text=True, cwd=tmp_path)
    assert out.stdout.strip() == f"robi {__version__}"

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen([str(robi), "serve", "--port", str(port), "--data-dir",
                               str(tmp_path / "data")], cwd=tmp_path, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(600):
            try:
                page = httpx.get(url + "/", timeout=2)
                break
            except httpx.HTTPError:
                time.sleep(0.1)
        else:
            raise AssertionError(server.stdout.read().decode())
        assert page.status_code == 200
        assert "The front end is not built" not in page.text
        # the page names its entry script; the chunks it loads later (three.js) come from the
        # installed wheel too
        scripts = [p.name for p in (STATIC / "assets").glob("*.js")]
        assert any(name in page.text for name in scripts)
        for name in scripts:
            asset = httpx.get(f"{url}/assets/{name}", timeout=10)
            assert asset.status_code == 200 and len(asset.content) > 1000
        assert httpx.get(url + "/api/presets", timeout=10).json()
    finally:
        server.terminate()
        server.wait(10)
