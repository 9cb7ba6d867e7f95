"""The command line: outputs, and bad input exits 2 with a message and no traceback."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

import robi
from robi.interfaces.cli.app import app

runner = CliRunner(env={"COLUMNS": "200", "NO_COLOR": "1"})


def _ok(args):
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return result.output


def _refused(args, message):
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)


def test_presets_and_model():
    assert "thesis-2006" in _ok(["presets"])
    out = _ok(["model"])
    assert "10.19073" in out and "-1.12339" in out and "DH table" in out
    assert '"LinkInertia"' in _ok(["schema"])


@pytest.mark.slow
def test_simulate_writes_netcdf_and_png(tmp_path):
    out = _ok(["simulate", "--omega0", "40", "--t-end", "2", "-o", str(tmp_path / "a.nc"),
               "--steer-torque", "sine:amplitude=0.1,frequency=1"])
    assert "wrote" in out
    ds = xr.open_dataset(tmp_path / "a.nc", engine="h5netcdf")
    assert ds.attrs["omega0"] == 40.0 and "Sine" in ds.attrs["torque_steer"]
    assert (tmp_path / "a.png").stat().st_size > 10_000


def test_simulate_writes_csv(tmp_path):
    _ok(["simulate", "--t-end", "0.5", "--no-plot", "-o", str(tmp_path / "a.csv"),
         "--lean-torque", "-3*lean_rate", "--method", "RK23"])
    assert (tmp_path / "a.csv").read_text().startswith("time [s],lean [rad]")
    assert not (tmp_path / "a.png").exists()


@pytest.mark.slow
def test_demo_writes_runs_and_overview(tmp_path):
    out = _ok(["demo", "--omega0", "10,40", "--t-end", "3", "-o", str(tmp_path)])
    assert "falls at" in out
    assert (tmp_path / "thesis-2006-speeds.png").exists()
    assert (tmp_path / "thesis-2006-omega40.nc").exists()


def test_bad_bicycle_file_exits_2(tmp_path, bicycle):
    bad = tmp_path / "bad.toml"
    bad.write_text(bicycle.to_toml().replace("mass = 2.548", "mass = -2.548"), encoding="utf-8")
    _refused(["model", "-b", str(bad)], "front_part.mass = -2.548")
    _refused(["simulate", "-b", str(bad), "-o", str(tmp_path / "x.nc")], "front_part.mass")
    assert not (tmp_path / "x.nc").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [(["simulate", "--method", "Euler"], "method = 'Euler'"),
     (["simulate", "--t-end", "-2"], "t_end = -2.0"),
     (["simulate", "--lean-torque", "__import__('os')"], "is not allowed"),
     (["simulate", "--wheel-torque", "step:when=1"], "allowed keys"),
     (["simulate", "-o", "run.txt"], "allowed: a file name ending in .nc or .csv"),
     (["simulate", "--omega0", "fast"], "fast"),
     (["model", "-b", "no-such-bike"], "no such preset or file"),
     (["demo", "--omega0", "10,x"], "comma-separated"),
     # each gave a traceback (exit 1), an OOM kill or pydantic's raw text before
     (["simulate", "--steer-torque", "9" * 309], "torques.steer = inf: must be a finite number"),
     (["simulate", "--steer-torque", "t*" + "9" * 309], "309 digits too large"),
     (["simulate", "--lean-torque", "-" * 341 + "t"], "nested 201 levels deep"),
     (["simulate", "--t-end", "1e6", "--output-dt", "1e-6"], "allowed: at most 2000000"),
     (["simulate", "--rider-mass", "1e9"], "rider.mass = 1000000000.0: Input should be less "
      "than or equal to 500 (rider mass (kg)"),
     (["sweep", "--grid", "omega0=0:1e9:1"], "allowed: at most 1,000,000 runs in one sweep"),
     (["sweep", "--grid", "omega0=1:2:1e-300"], "more than 1,000,000 values"),
     (["sweep", "--grid", "omega0=0:1000:1", "--grid", "lean0=0:1:0.0001"],
      "grid: 10,011,001 runs; allowed: at most 1,000,000"),
     (["sweep", "--grid", "omega0=1:1e400:1"], "(finite numbers)"),
     (["stability", "--omega-max", "1e308"], "allowed: a wheel rate > 0 and ≤ 10000 rad/s"),
     (["whipple", "--v-max", "1e308"], "allowed: a speed > 0 and ≤ 1000 m/s"),
     (["compare", "--v-max", "1e200"], "allowed: a speed > 0 and ≤ 1000 m/s"),
     (["sweep", "--grid", "rider_mass=-5"], "rider.mass = -5.0: Input should be greater than 0 "
      "(rider mass (kg)")],
)
def test_bad_input_exits_2_without_traceback(args, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _refused(args, message)


@pytest.mark.slow
def test_a_raised_tolerance_is_said(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "robi", "simulate", "--rtol", "1e-300",
                           "--t-end", "0.1", "-o", str(tmp_path / "r.nc")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    said = [line for line in proc.stderr.splitlines()  # less a first run's compile notice
            if not line.startswith("robi: compiling")]
    assert said == ["warning: rtol = 1e-300 is below 100 machine epsilons; the run uses rtol = "
                    "2.22e-14"]  # before: raised silently
    assert xr.open_dataset(tmp_path / "r.nc").attrs["rtol"] == pytest.approx(2.22e-14, rel=1e-3)


@pytest.mark.slow
def test_installed_entry_point_exits_2(tmp_path):
    exe = shutil.which("robi") or str(__import__("pathlib").Path(sys.executable).with_name("robi"))
    proc = subprocess.run([exe, "simulate", "--rtol", "-1", "-o", str(tmp_path / "r.nc")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "rtol = -1.0" in proc.stderr and "Traceback" not in proc.stderr


def test_bicycle_show_prints_parts_and_links(tmp_path):
    out = _ok(["bicycle", "show", "robi-components", "--rider", "--png", str(tmp_path / "b.png")])
    assert "pedal disk" in out and "wheel hold centre" in out and "rider: 50.50 kg" in out
    assert "rear_part" in out and "front_wheel" in out
    assert (tmp_path / "b.png").stat().st_size > 20_000
    assert "mass   22.9029 kg" in _ok(["bicycle", "show", "thesis-2006"])


def test_bicycle_new_writes_an_editable_file(tmp_path):
    path = tmp_path / "mine.toml"
    _ok(["bicycle", "new", "mine", "-o", str(path)])
    text = path.read_text(encoding="utf-8")
    assert 'name = "mine"' in text and "[components.pedal_disk]" in text
    edited = text.replace("bottom_bracket_height = 0.2376", "bottom_bracket_height = 0.25")
    path.write_text(edited, encoding="utf-8")
    assert "mine" in _ok(["bicycle", "show", str(path)])
    _refused(["bicycle", "new", "mine", "-o", str(path)], "exists")
    assert path.read_text(encoding="utf-8") == edited  # nothing saved is lost


def test_bicycle_show_refuses_a_bad_file(tmp_path):
    bad = tmp_path / "bad.toml"
    text = (__import__("robi").load("robi-components")).to_toml()
    bad.write_text(text.replace("fork_crown_height = 0.715", "fork_crown_height = 0.4"),
                   encoding="utf-8")
    _refused(["bicycle", "show", str(bad)], "the crown must clear the front tyre")


def test_stability_writes_eigenvalues_with_and_without_rider(tmp_path):
    out = _ok(["stability", "--points", "30", "-o", str(tmp_path / "s")])
    assert "never stable: True" in out and "rider 50.5 kg" in out
    import numpy as np

    table = np.loadtxt(tmp_path / "s.csv", delimiter=",", skiprows=1)
    assert table.shape == (30, 2 + 2 * 8)
    assert (tmp_path / "s.png").stat().st_size > 20_000
    _refused(["stability", "--omega-max", "-5"], "--omega-max = -5.0")


def test_simulate_with_a_rider(tmp_path):
    _ok(["simulate", "--rider-mass", "50.5", "--t-end", "1", "--no-plot", "-o",
         str(tmp_path / "r.nc")])
    ds = xr.open_dataset(tmp_path / "r.nc", engine="h5netcdf")
    assert "[rider]" in ds.attrs["bicycle_toml"]
    _refused(["simulate", "--rider-mass", "-3", "-o", str(tmp_path / "x.nc")], "--rider-mass")


def test_simulate_with_a_leaning_rider(tmp_path):
    _ok(["simulate", "--rider-mass", "70", "--rider-lean-stiffness", "300", "--rider-lean-damping",
         "20", "--rider-lean0", "0.1", "--rider-lean-torque", "sine:amplitude=5,frequency=1",
         "--t-end", "1", "-o", str(tmp_path / "r.nc")])
    ds = xr.open_dataset(tmp_path / "r.nc", engine="h5netcdf")
    assert ds["rider_lean"].attrs["units"] == "rad" and float(ds["rider_lean"][0]) == 0.1
    assert list(ds["joint"].values) == ["lean", "steer", "wheel", "rider_lean"]
    assert "Sine" in ds.attrs["torque_rider_lean"]
    assert "stiffness = 300.0" in ds.attrs["bicycle_toml"]
    assert (tmp_path / "r.png").stat().st_size > 10_000
    _ok(["simulate", "--rider-mass", "70", "--rider-lean-damping", "5", "--t-end", "0.2",
         "--no-plot", "-o", str(tmp_path / "r.csv")])
    header = (tmp_path / "r.csv").read_text(encoding="utf-8").splitlines()[0]
    assert "rider_lean" in header
    _refused(["simulate", "--rider-lean-stiffness", "300", "-o", str(tmp_path / "x.nc")],
             "the bicycle has no rider to lean")
    _refused(["simulate", "--rider-mass", "70", "--rider-lean-stiffness", "-3", "-o",
              str(tmp_path / "x.nc")], "rider.hinge.stiffness = -3.0")
    _refused(["simulate", "--rider-mass", "70", "--rider-lean0", "0.1", "-o",
              str(tmp_path / "x.nc")], "the rider does not lean")
    _refused(["simulate", "--controller", "lqr", "--lqr-actuators", "rider_lean", "-o",
              str(tmp_path / "x.nc")], "rider_lean needs a leaning rider")


@pytest.mark.slow
def test_hands_free_from_the_command_line(tmp_path):
    """A leaning rider balancing the Whipple bicycle by the hip alone, then the study."""
    out = _ok(["whipple-run", "-b", "thesis-2006", "--rider-mass", "70",
               "--rider-lean-stiffness", "400", "--rider-lean-damping", "20", "--speed", "4",
               "--roll0", "0.05", "--t-end", "6", "--controller", "lqr", "--lqr-actuators",
               "rider_lean", "--limits", "1000,1000,1000,150", "-o", str(tmp_path / "hf.nc")])
    ds = xr.open_dataset(tmp_path / "hf.nc", engine="h5netcdf")
    assert abs(float(ds.lean[-1])) < 0.01 and float(abs(ds.control_torque[:, 1]).max()) == 0.0
    assert 1.0 < float(abs(ds.control_torque[:, 3]).max()) <= 150.0
    out = _ok(["hands-free", "--speeds", "2,5", "--models", "whipple", "--schemes",
               "hands-free", "-o", str(tmp_path / "study")])
    assert "whipple: hands-free balance recovers from 3° of lean from 5 m/s" in out
    assert (tmp_path / "study" / "hands-free.html").exists()
    _refused(["hands-free", "--schemes", "feet", "-o", str(tmp_path / "x")], "schemes: 'feet'")
    _refused(["whipple-run", "-b", "thesis-2006", "--rider-mass", "70",
              "--rider-lean-stiffness", "400", "--controller", "lqr", "--limits", "1,2",
              "-o", str(tmp_path / "x.nc")], "or four, ',RIDER_LEAN'")


@pytest.mark.slow
def test_the_rider_study_from_the_command_line(tmp_path):
    out = _ok(["rider-study", "--omegas", "20,60", "--stiffness", "100,1000", "--damping", "0",
               "--rider-masses", "70", "--t-end", "5", "-o", str(tmp_path / "rs")])
    assert "rider 70 kg: onset of oscillation" in out and "rider-study.html" in out
    ds = xr.open_dataset(tmp_path / "rs" / "rider-study.nc", engine="h5netcdf")
    assert ds.time_to_fall_passive.shape == (1, 1, 2, 1, 2)
    _refused(["rider-study", "--damping", "-1", "-o", str(tmp_path / "x")],
             "--damping = '-1': allowed: comma-separated values ≥ 0")
    _refused(["rider-study", "--stiffness", "0", "-o", str(tmp_path / "x")], "--stiffness")


def test_compare_writes_both_models(tmp_path):
    out = _ok(["compare", "--points", "40", "-o", str(tmp_path / "c")])
    assert "Whipple (rolling): self-stable from 3.55" in out
    assert "ROBI (thesis): not self-stable from" in out
    assert (tmp_path / "c.png").stat().st_size > 20_000
    header = (tmp_path / "c.csv").read_text(encoding="utf-8").splitlines()[0]
    assert "whipple_re0 [1/s]" in header and "robi_im3 [1/s]" in header


@pytest.mark.slow
def test_study_command_writes_report(tmp_path):
    out = _ok(["study", "--t-end", "8", "--omegas", "10,40", "--omegas-rider", "40",
               "-o", str(tmp_path)])
    assert "onset of oscillation" in out
    assert (tmp_path / "report.html").exists() and (tmp_path / "study.nc").exists()
    _refused(["study", "--rider-mass", "0"], "--rider-mass = 0.0")
    _refused(["study", "--omegas", "10,x"], "--omegas = '10,x'")


def test_sweep_command_writes_and_resumes(tmp_path):
    args = ["sweep", "--grid", "omega0=10:60:25", "--grid", "rider_mass=0,50.5", "--t-end", "8",
            "--store", str(tmp_path / "store"), "-o", str(tmp_path / "s.nc")]
    assert "6 runs in 2 chunks (2 computed, 0 reused)" in _ok(args)
    assert "(0 computed, 2 reused)" in _ok(args)
    ds = xr.open_dataset(tmp_path / "s.nc", engine="h5netcdf")
    assert ds.time_to_fall.dims == ("omega0", "rider_mass")
    _refused(["sweep", "--grid", "omega0=abc"], "--grid = 'omega0=abc'")
    _refused(["sweep", "--grid", "colour=1,2"], "'colour' is not a field")


def test_whipple_command(tmp_path):
    out = _ok(["whipple", "-o", str(tmp_path / "w")])
    assert "weave speed 4.292383 m/s, capsize speed 6.024262 m/s" in out
    assert "Browser" in _ok(["whipple", "--list"])
    assert "robi-components: weave speed" in _ok(["whipple", "-b", "robi-components", "-o",
                                                  str(tmp_path / "r")])
    _refused(["whipple", "-b", "Nope"], "measured bicycles: Benchmark")


@pytest.mark.slow
def test_whipple_run_command(tmp_path):
    import xarray as xr

    out = _ok(["whipple-run", "--speed", "5", "--roll0", "0.05", "-o", str(tmp_path / "w.nc")])
    assert "reached the end" in out
    with xr.open_dataset(tmp_path / "w.nc") as ds:
        assert ds.lean.attrs["units"] == "rad" and abs(float(ds.lean[-1])) < 0.01
        assert ds.x_front.attrs["units"] == "m"
    assert (tmp_path / "w.png").stat().st_size > 10_000
    out = _ok(["whipple-run", "-b", "Browser", "--speed", "2", "--t-end", "5", "--no-plot",
               "-o", str(tmp_path / "b.csv")])
    assert "the steer reached 80.21° (the steer limit)" in out  # at 2 m/s the steer runs away
    header = (tmp_path / "b.csv").read_text(encoding="utf-8").splitlines()[0]
    assert "x_front [m]" in header and "torque_wheel [N m]" in header
    _refused(["whipple-run", "--roll-torque", "import os"], "torques.lean")
    _refused(["whipple-run", "--roll0", "2"], "lean0 = 2.0")
    _refused(["whipple-run", "-b", "Nope"], "measured bicycles: Benchmark")
    result = runner.invoke(app, ["whipple-run", "--t-end", "0.1", "--no-plot", "-o",
                                 str(tmp_path / "n.nc")])
    assert result.exit_code == 0 and "'robi whipple-run' is deprecated" in result.output
    assert "robi simulate --model whipple" in result.output


@pytest.mark.slow
def test_simulate_runs_every_registered_model_by_its_start(tmp_path):
    """One simulate command for every model: its start field and solver defaults are the
    registry's, --speed or --omega0 overrides, and the run's figure is its model's."""
    import xarray as xr

    from robi.models import entries

    for e in entries():
        out = _ok(["simulate", "--model", e.kind, "--t-end", "0.5", "--lean0", "0.02",
                   "-o", str(tmp_path / f"{e.kind}.nc")])
        assert "reached the end" in out
        with xr.open_dataset(tmp_path / f"{e.kind}.nc") as ds:
            assert ds.attrs["model"] == e.kind and ds.attrs["method"] == e.run_defaults["method"]
            model = e.build(robi.load("thesis-2006"))
            want = (e.start.default * abs(model.sensors[1]) if e.start.units == "rad/s"
                    else e.start.default)
            assert float(ds.speed[0]) == pytest.approx(want, rel=1e-9)
        assert (tmp_path / f"{e.kind}.png").stat().st_size > 10_000
    # the same start two ways: a speed, or the sensed wheel's rate
    _ok(["simulate", "-m", "whipple", "--speed", "4", "--t-end", "0.2", "--no-plot", "-o",
         str(tmp_path / "v.nc")])
    radius = abs(robi.model_of(robi.load("thesis-2006"), "whipple").sensors[1])
    _ok(["simulate", "-m", "whipple", "--omega0", str(4 / radius), "--t-end", "0.2",
         "--no-plot", "-o", str(tmp_path / "w.nc")])
    with xr.open_dataset(tmp_path / "v.nc") as v, xr.open_dataset(tmp_path / "w.nc") as w:
        np.testing.assert_allclose(v.lean.values, w.lean.values, atol=1e-12)
        assert float(w.speed[0]) == pytest.approx(4.0) and w.attrs["omega0"] > 0
    _refused(["simulate", "--model", "unicycle"], "--model = 'unicycle': allowed: robi, whipple")
    _refused(["simulate", "--speed", "3", "--omega0", "9"], "allowed: one of them")
    _refused(["simulate", "-m", "whipple", "--engine", "reference"],
             "the whipple model has no reference equations")
    _refused(["simulate", "-m", "whipple", "-b", "Browser"], "Browser")
    out = _ok(["simulate", "-m", "whipple", "--method", "Radau", "--t-end", "0.2", "--no-plot",
               "-o", str(tmp_path / "r.nc")])
    with xr.open_dataset(tmp_path / "r.nc") as r:
        assert r.attrs["engine"] == "scipy" and r.attrs["method"] == "Radau"


@pytest.mark.slow
def test_unwritable_output_exits_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    exe = shutil.which("robi") or str(__import__("pathlib").Path(sys.executable).with_name("robi"))
    proc = subprocess.run([exe, "demo", "--omega0", "10", "--t-end", "1", "-o",
                           str(blocker / "sub")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert "error: cannot write" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.slow
def test_controllers_from_the_command_line(tmp_path):
    import xarray as xr

    out = _ok(["whipple-run", "--speed", "2", "--roll0", "0.17", "--controller", "lqr",
               "--limits", "1e9,20,1e9", "--no-plot", "-o", str(tmp_path / "w.nc")])
    assert "reached the end" in out
    with xr.open_dataset(tmp_path / "w.nc") as ds:
        assert abs(float(ds.lean[-1])) < 1e-3 and float(abs(ds.control_torque).max()) <= 20.0
    out = _ok(["simulate", "--omega0", "20", "--lean0", "0.17", "--controller", "lqr",
               "--no-plot", "-o", str(tmp_path / "r.nc")])
    assert "reached the end" in out  # without a controller it falls within a second
    # what the sampled loop does, said beside the run (the API and the GUI say it too)
    assert "controller: Stable near upright as run (sampled every 2 ms: every |z| < 1" in out
    _refused(["simulate", "--controller", "magic"], "allowed: none, lqr, scheduled, pid")
    _refused(["whipple-run", "--controller", "pid", "--limits", "1,2"], "three torques > 0")
    out = _ok(["simulate", "-m", "whipple", "-b", "Benchmark", "--speed", "2", "--lean0",
               "0.17", "--controller", "lqr", "--limits", "1e9,20,1e9", "--method", "DOP853",
               "--rtol", "1e-9", "--fall-angle", "1", "--no-plot", "-o", str(tmp_path / "g.nc")])
    with xr.open_dataset(tmp_path / "w.nc") as w, xr.open_dataset(tmp_path / "g.nc") as g:
        # the alias is simulate: the measured benchmark as parameters, or as a description
        np.testing.assert_allclose(w.lean.values, g.lean.values, atol=1e-9)


@pytest.mark.parametrize("fork", ["1", ""])
@pytest.mark.slow
def test_the_figure_is_the_same_drawn_beside_or_in_the_process(tmp_path, fork):
    """robi simulate draws its PNG in a forked helper (matplotlib imported meanwhile)."""
    import os

    env = {**os.environ, "ROBI_NO_FORK": "" if fork else "1"}
    out = tmp_path / "run.nc"
    proc = subprocess.run([sys.executable, "-m", "robi", "simulate", "--t-end", "1", "-o",
                           str(out)], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    png = out.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    assert f"wrote {out}, {png}" in proc.stdout
    # a figure that cannot be saved is exit 2 in words, from the helper too
    proc = subprocess.run([sys.executable, "-m", "robi", "simulate", "--t-end", "1", "-o",
                           str(out), "--png", str(tmp_path / "no-such-dir" / "x" / "f.png")],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 2 and "could not save f.png: the folder does not exist" in \
        proc.stderr and "Traceback" not in proc.stderr, proc.stderr


@pytest.mark.slow
def test_the_helpers_prepared_figure_is_pixel_for_pixel_the_one_drawn_in_the_process(tmp_path):
    """The helper draws on panels it built ahead (robi.viz.plots.warm_up): the same picture."""
    import os

    from matplotlib.image import imread

    pngs = []
    for fork in ("", "1"):
        out = tmp_path / f"fork{fork or 0}.nc"
        proc = subprocess.run([sys.executable, "-m", "robi", "simulate", "--t-end", "2", "-o",
                               str(out)], capture_output=True, text=True, timeout=120,
                              env={**os.environ, "ROBI_NO_FORK": "" if fork else "1"})
        assert proc.returncode == 0, proc.stderr
        pngs.append(imread(out.with_suffix(".png")))
    np.testing.assert_array_equal(*pngs)


@pytest.mark.slow
def test_a_simulation_loads_no_more_than_it_uses(tmp_path):
    """Start-up is most of a command's time: numba's cached machine code loads without its
    whole compiler (before: every lowering registry, numpy's linear algebra through numba's
    np.interp and with it scipy.linalg: 0.4-0.9 s), the figure's libraries stay unloaded."""
    code = ("import sys\nfrom robi.interfaces.cli.app import app\n"
            "app(['simulate', '--t-end', '1', '--no-plot', '-o', sys.argv[1],"
            " '--lean-torque', 'table:0=0;1=0.5'], standalone_mode=False)\n"
            "print('loaded:', sorted(m for m in ('scipy.linalg', 'numba.np.arraymath',"
            " 'numba.np.random.generator_methods', 'matplotlib', 'xarray', 'rich')"
            " if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "r.nc")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "reached the end" in proc.stdout and "loaded: []" in proc.stdout, proc.stdout


def test_version_answers_without_the_command_line_library():
    """``robi --version`` prints the package's version without importing typer (0.2 s)."""
    from robi._version import __version__

    code = ("import sys\nsys.argv = ['robi', '--version']\n"
            "from robi.interfaces.cli import main\nmain()\n"
            "print('typer loaded:', 'typer' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split("\n")[:2] == [f"robi {__version__}", "typer loaded: False"]
    # beside other options it is typer's eager option, with the same answer
    proc = subprocess.run([sys.executable, "-m", "robi", "--version", "simulate"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout == f"robi {__version__}\n", proc.stderr


@pytest.mark.slow
def test_a_study_command_loads_neither_dask_nor_blas_threads(tmp_path):
    """xarray's first Dataset would import dask and dask.array (0.7 s) only to ask whether the
    data are dask arrays, and OpenBLAS's threads would spin beside the runs' processes after
    each small matrix call (together 2 s of a `robi control`'s wall time on two cores)."""
    code = ("import os, sys\n"
            "sys.argv = ['robi', 'control', '--models', 'robi', '--controllers', 'lqr',"
            " '--speeds', '3', '--bisections', '1', '-o', sys.argv[1]]\n"
            "from robi.interfaces.cli import main\n"
            "try:\n    main()\nexcept SystemExit as exc:\n    assert not exc.code, exc.code\n"
            "print('dask', sys.modules.get('dask', 'unloaded'), 'threads',"
            " os.environ['OPENBLAS_NUM_THREADS'])\n")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "c")], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "dask None threads 1" in proc.stdout, proc.stdout
    with xr.open_dataset(tmp_path / "c" / "control.nc") as ds:  # the file as ever
        assert ds.region_of_attraction.shape == (1, 2, 1, 1)
    # a user's own thread count stands
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "d")],
                          env={**env, "OPENBLAS_NUM_THREADS": "2"}, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0 and "threads 2" in proc.stdout, proc.stderr


@pytest.mark.slow
def test_the_last_exit_handler_freezes_the_collector(tmp_path):
    """Exit without the interpreter's last collections over every object numba and xarray
    made (0.25-0.45 s of each command): gc.freeze runs after the other exit handlers."""
    code = ("import atexit, gc, os, sys\n"
            "atexit.register(lambda: os.write(1, f'frozen {gc.get_freeze_count()}'.encode()))\n"
            "sys.argv = ['robi', 'simulate', '--t-end', '0.5', '--no-plot', '-o', sys.argv[1]]\n"
            "from robi.interfaces.cli import main\nmain()\n")
    proc = subprocess.run([sys.executable, "-c", code, "r.nc"], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "reached the end" in proc.stdout
    frozen = int(proc.stdout.rsplit("frozen ", 1)[1])
    assert frozen > 10_000, proc.stdout  # before: 0


def test_command_annotations_are_not_strings():
    """typer evaluates string annotations with eval and compile: 40-60 ms of each start-up."""
    from robi.interfaces.cli.app import app

    def callbacks(typer_app):
        for info in typer_app.registered_commands:
            yield info.callback
        for group in typer_app.registered_groups:
            yield from callbacks(group.typer_instance)

    found = list(callbacks(app))
    assert len(found) > 10
    for fn in found:
        strings = [k for k, v in fn.__annotations__.items() if isinstance(v, str)]
        assert not strings, (fn.__name__, strings)


def _on_a_terminal(args: list[str], cwd) -> tuple[int, str]:
    """Run the robi command on a pseudo-terminal of 100 columns: (exit code, what it showed)."""
    import fcntl
    import os
    import pty
    import struct
    import termios

    main, sub = pty.openpty()
    fcntl.ioctl(sub, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))
    proc = subprocess.Popen([sys.executable, "-m", "robi", *args], stdin=sub, stdout=sub,
                            stderr=sub, cwd=cwd, close_fds=True)
    os.close(sub)
    shown = b""
    while True:
        try:
            chunk = os.read(main, 65536)
        except OSError:
            break
        if not chunk:
            break
        shown += chunk
    os.close(main)
    return proc.wait(120), shown.decode(errors="replace")


@pytest.mark.parametrize("args, bar", [
    (["study", "--omegas", "20,40,60", "--omegas-rider", "40", "--t-end", "3"], "study:"),
    (["control", "--speeds", "3", "--models", "robi", "--controllers", "lqr,pid"], "control:"),
    (["sweep", "--grid", "omega0=20:60:20", "--t-end", "2"], "sweep:"),
])
@pytest.mark.slow
def test_long_commands_show_progress_on_a_terminal_and_are_quiet_when_piped(tmp_path, args,
                                                                           bar):
    code, shown = _on_a_terminal(args, tmp_path)
    assert code == 0, shown
    assert bar in shown and re.search(r"%\|.*\| \d+/\d+ \[", shown)  # a tqdm bar
    proc = subprocess.run([sys.executable, "-m", "robi", *args], capture_output=True,
                          text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert bar not in proc.stderr and "%|" not in proc.stderr  # nothing when piped


def test_bicycle_show_and_model_name_their_inertia_reference():
    import numpy as np

    from robi.bicycle import load

    shown = _ok(["bicycle", "show", "thesis-2006"])
    model = _ok(["model", "-b", "thesis-2006"])
    assert "moments about the frame origin" in shown and "about the centre of mass" in shown
    assert "inertia tensor about the COM" in model and "frame origin" in model
    c = load("thesis-2006").links[0].inertia_about_com()
    assert f"COM Ixx {c[0, 0]:.4f}" in shown and f"{c[0, 0]:10.5f}" in model
    assert np.isclose(c[0, 0], 1.89532, atol=1e-5)


def test_a_progress_bar_starts_no_thread():
    """tqdm starts a monitor thread with every bar, shown or not; a second thread would stop
    the study, control and sweep commands from forking their helpers (they then shared one
    process: the control report drew its four figures one after another, 4.1 s against 2.8)."""
    import threading

    from robi.interfaces.cli._common import _bar

    before = threading.active_count()
    with _bar(3, "test", "case") as bar:
        bar.update(1)
        assert threading.active_count() == before


@pytest.mark.parametrize(("option", "message"), [
    (["--design-speed", "-1"], "--design-speed = -1.0: allowed"),
    (["--design-speed", "1e6"], "--design-speed = 1000000.0: allowed"),
    (["--design-speed", "nan"], "--design-speed = nan: allowed"),
    (["--lqr-actuators", ","], "--lqr-actuators = ',': allowed: distinct ones"),
    (["--lqr-actuators", "steer,steer"], "--lqr-actuators = 'steer,steer': allowed"),
])
def test_a_controller_out_of_the_apis_bounds_is_refused(tmp_path, option, message):
    """The API's bounds in the command line too (it accepted these, or said 'the LQR problem
    has no solution' for nan: issue 33)."""
    _refused(["simulate", "--controller", "lqr", *option, "-o", str(tmp_path / "r.nc")],
             message)
