"""The registry (robi.models) is the one door: every model is described there once, and no module
outside the models' own packages keeps a table of models or branches on a model's name.

An AST walk of the package, as tests/test_layers.py walks its imports: a comparison with a
model's name, a dict keyed by model names, a sort on one, or a model told apart by its
coordinate count (``model.n > 3``) fails here, with the file and line."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import robi
from robi import models
from robi.simulation import simulate

PACKAGE = Path(robi.__file__).parent
KINDS = set(models.kinds())

#: where a model's own name belongs: the registry, the models' packages, their generators
OWN = ("models.py", "arm/", "whipple/", "_codegen/", "viz/scene.py")
#: still naming models, each for a reason, each to go (none now)
PENDING: dict[str, str] = {}


def _name(node: ast.AST) -> str | None:
    return node.value if isinstance(node, ast.Constant) and node.value in KINDS else None


def _findings(tree: ast.AST) -> list[tuple[int, str]]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            named = [s for s in sides if _name(s)]
            named += [e for s in sides if isinstance(s, ast.Tuple | ast.List | ast.Set)
                      for e in s.elts if _name(e)]
            if named:
                found.append((node.lineno, f"compares with the model name {_name(named[0])!r}"))
            for s in sides:  # model.n > 3: a model told apart by its coordinates
                if isinstance(s, ast.Attribute) and s.attr == "n" and any(
                        isinstance(o, ast.Constant) and isinstance(o.value, int)
                        for o in sides):
                    found.append((node.lineno, "tells models apart by their coordinate count"))
        elif isinstance(node, ast.Dict):
            keys = [k for k in node.keys if k is not None and _name(k)]
            if keys:
                found.append((node.lineno, f"a table keyed by model name ({_name(keys[0])!r})"))
        elif isinstance(node, ast.Match):
            found.append((node.lineno, "a match statement (on a model?)"))
    return found


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if not rel.startswith(OWN) and rel not in PENDING:
            yield rel, path


def test_no_module_outside_the_models_names_a_model():
    bad = [f"{rel}:{line}: {what}" for rel, path in _modules()
           for line, what in _findings(ast.parse(path.read_text(encoding="utf-8")))]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("source, caught", [
    ("if model.kind == 'whipple': pass", "compares with the model name 'whipple'"),
    ("x = kind in ('robi', 'pendulum')", "compares with the model name 'robi'"),
    ("if model.n > 3: pass", "coordinate count"),
    ("FIGURES = {'robi': f, 'whipple': g}", "a table keyed by model name"),
    ("tasks.sort(key=lambda t: t.kind != 'whipple')", "compares with the model name"),
])
def test_the_walk_catches_what_it_is_for(source, caught):
    assert any(caught in what for _, what in _findings(ast.parse(source)))


def test_the_walk_lets_the_registry_be_asked():
    source = ("layout = entry(kind).figure if kind in kinds() else 'any'\n"
              "tasks.sort(key=lambda t: -entry(t.kind).cost)\n"
              "torques = {'lean': a, 'steer': b}\n")
    assert _findings(ast.parse(source)) == []


def test_every_pending_exception_still_names_a_model():
    """An exception that no longer names a model is stale: remove it from PENDING."""
    for rel in PENDING:
        assert _findings(ast.parse((PACKAGE / rel).read_text(encoding="utf-8"))), rel


def test_every_entry_is_complete_and_builds_what_it_says():
    bike = robi.load("thesis-2006")
    for e in models.entries():
        model = e.build(bike)
        assert model.kind == e.kind and e.title and e.description
        assert e.figure in models.FIGURE_LAYOUTS and e.capabilities <= set(models.CAPABILITIES)
        assert e.start.units in ("m/s", "rad/s") and e.start.default > 0
        if e.scene is not None:
            assert callable(models.resolve(e.scene))
        assert e.describe()["kind"] == e.kind


@pytest.mark.parametrize("fields, message", [
    ({"kind": "Robi"}, "kind = 'Robi': allowed: a lower-case identifier"),
    ({"capabilities": {"flies"}}, "capabilities = ['flies']: allowed: rolls"),
    ({"figure": "pie"}, "figure = 'pie': allowed: chain, rolling, any"),
    ({"cost": 0}, "cost = 0: allowed: a number > 0"),
    ({"run_defaults": {"speed": 3}}, "run_defaults = ['speed']: allowed: method, rtol, atol"),
])
def test_a_bad_entry_is_refused_naming_the_field(fields, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        models.ModelEntry(**{"kind": "toy", "title": "toy", "factory": "x:y", **fields})


def test_an_unknown_kind_names_the_registered_ones():
    with pytest.raises(ValueError, match="model = 'unicycle': allowed: robi, whipple"):
        models.entry("unicycle")
    with pytest.raises(ValueError, match="start.units = 'km/h': allowed: m/s, rad/s"):
        models.StartSpeed("speed", "km/h", "speed", 5.0)


@pytest.mark.parametrize("kind", models.kinds())
def test_every_model_speaks_one_vocabulary(kind):
    """Every registered model's run says lean, steer, wheel and rider_lean: the torque over
    one axis, ``actuator``, labelled with the model's actuators; no name, label or attribute
    says roll or drive (the Whipple bicycle's old words)."""
    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": 300.0})
    model = models.model_of(bike, kind)
    assert model.actuators == ("lean", "steer", "wheel", "rider_lean")
    run = simulate(model, 0.2, 4.0, lean0=0.01, start={"rider_lean": 0.01})
    for name in ("lean", "steer", "lean_rate", "steer_rate", "speed", "rider_lean"):
        assert name in run, name
    assert run.dims("torque") == ("time", "actuator")
    assert list(run.coords["actuator"][1]) == list(model.actuators)
    words = [*run, *run.coords, *run.attrs, *run.coords["actuator"][1]]
    words += [attrs.get("long_name", "") for _, _, attrs in run.variables.values()]
    for word in words:  # Moore's coordinate q4 may be named as his: "(Moore's roll q4)"
        said = str(word).lower().replace("moore's roll", "")
        assert not re.search(r"(?<![a-z])(roll|drive)(?![a-z])", said), (kind, word)


@pytest.mark.parametrize("kind", ["robi", "whipple"])
def test_every_model_says_how_a_run_ended_in_words_and_degrees(kind):
    """"A termination event occurred: the bicycle fell (|lean| reached fall_angle)" and "The
    solver successfully reached the end of the integration interval" were SciPy's words and a
    variable's name; a user reads an angle in degrees (issue 32, item 6)."""
    import math

    model = robi.model_of(robi.load("robi-components"), kind)
    fell = simulate(model, t_end=10.0, speed=3.0, lean0=0.05, fall_angle=math.radians(30))
    t = float(fell.attrs["t_event"])
    assert fell.attrs["message"] == (f"The bicycle fell at t = {t:.4g} s: its lean reached 30° "
                                     "(the fall angle).")
    assert abs(abs(float(fell.lean[-1])) - math.radians(30)) < 1e-6
    ended = simulate(model, t_end=0.5, speed=5.0)
    assert ended.attrs["message"] == "The run reached the end, t = 0.5 s."


@pytest.mark.parametrize("kind", ["robi", "whipple"])
def test_a_leaning_riders_run_ends_at_the_hips_range_of_motion(kind):
    """The upper body turned −5.4 rad (300°) relative to the frame in a run that "worked"
    (issue 32, item 3): a hip has a human's range, and a run ends when it is reached."""
    import math

    bike = robi.load("robi-components").with_rider(mass=70.0, hinge={"stiffness": 0.0})
    for degrees in (35.0, 60.0):
        if degrees != 35.0:
            bike = bike.with_rider(mass=70.0, hinge={"stiffness": 0.0,
                                                     "range_of_motion": math.radians(degrees)})
        run = simulate(robi.model_of(bike, kind), t_end=5.0, speed=5.0, lean0=0.05)
        assert abs(float(run.rider_lean[-1])) == pytest.approx(math.radians(degrees), abs=1e-6)
        assert run.attrs["message"].endswith(f"the rider's lean on the hip reached "
                                             f"{degrees:g}° (the hip's range of motion).")
