"""Torque inputs: every kind evaluates as its formula says; expressions are parsed, never run."""

from __future__ import annotations

import builtins
import math

import numpy as np
import pytest

from robi.inputs import (
    Constant,
    Expression,
    InputError,
    PiecewiseLinear,
    PulseTrain,
    Ramp,
    Sine,
    Step,
    compile_inputs,
    parse_input,
)

Z = [0.0, 0.0, 0.0]
TIMES = np.linspace(-1, 7, 161)


def _series(inp):
    return np.array([inp.evaluate(t, Z, Z) for t in TIMES])


def test_constant():
    np.testing.assert_array_equal(_series(Constant(2.5)), 2.5)


def test_step():
    np.testing.assert_array_equal(_series(Step(time=1.0, value=2.0, initial=-1.0)),
                                  np.where(TIMES >= 1.0, 2.0, -1.0))


def test_ramp():
    np.testing.assert_allclose(_series(Ramp(start=1.0, slope=0.5, end=3.0, initial=1.0)),
                               1.0 + 0.5 * np.clip(TIMES - 1.0, 0, 2.0), atol=1e-15)
    np.testing.assert_allclose(_series(Ramp(start=0.0, slope=2.0)),
                               2.0 * np.clip(TIMES, 0, None), atol=1e-15)


def test_sine():
    np.testing.assert_allclose(_series(Sine(amplitude=2, frequency=0.5, phase=0.3, offset=1)),
                               1 + 2 * np.sin(2 * np.pi * 0.5 * TIMES + 0.3), atol=1e-14)


def test_pulse_train():
    got = _series(PulseTrain(amplitude=5, period=2, width=0.5, start=1, base=0.5))
    on = (TIMES >= 1) & (np.mod(TIMES - 1, 2) < 0.5)
    np.testing.assert_array_equal(got, np.where(on, 5.0, 0.5))


def test_piecewise_linear():
    inp = PiecewiseLinear((0.0, 1.0, 3.0), (0.0, 2.0, -1.0))
    np.testing.assert_allclose(_series(inp), np.interp(TIMES, [0, 1, 3], [0, 2, -1]), atol=1e-15)


@pytest.mark.parametrize("npts", [1, 2, 3, 17])
def test_piecewise_linear_is_numpys_interp_bit_for_bit(npts):
    """The compiled table (written out, not numba's np.interp) gives numpy's every bit."""
    rng = np.random.default_rng(npts)
    xs = np.cumsum(rng.uniform(0.01, 2.0, npts)) - 3.0
    ys = rng.normal(0, 50, npts)
    if npts > 2:
        ys[1] = ys[2]  # a flat piece
    inp = PiecewiseLinear(tuple(xs), tuple(ys))
    ts = np.concatenate([xs, xs - 1e-9, xs + 1e-9, rng.uniform(xs[0] - 2, xs[-1] + 2, 400),
                         [-1e300, 1e300]])
    got = np.array([inp.evaluate(t, Z, Z) for t in ts])
    np.testing.assert_array_equal(got, np.interp(ts, xs, ys))


def test_expression_of_time_and_state():
    e = Expression("-30*lean - 5*lean_rate + 0.2*sin(2*pi*t) + (1 if steer > 0 else -1)")
    q, qd = [0.1, 0.2, 0.0], [0.4, 0.0, 9.0]
    expected = -30 * 0.1 - 5 * 0.4 + 0.2 * math.sin(2 * math.pi * 0.3) + 1
    assert e.evaluate(0.3, q, qd) == pytest.approx(expected, abs=1e-13)
    assert Expression("omega**2 / wheel_rate").evaluate(0, Z, [0, 0, 3.0]) == pytest.approx(3.0)
    f = Expression("clip(atan2(steer, lean), -1, 1) + max(t, 2) + hypot(3, 4) + mod(t, 0.25)")
    assert f.evaluate(1.1, [1.0, 1.0, 0], Z) == pytest.approx(math.pi / 4 + 2 + 5 + 0.1)


@pytest.mark.parametrize(
    "text",
    ["__import__('os').system('true')", "().__class__", "lean.real", "open('x')",
     "lambda: 1", "[1, 2][0]", "'a'", "sin(x=1)", "exit()", "t if t else", "a = 1",
     "sin(1, 2)", "True + 1", "1 < t < 2"],
)
def test_expressions_outside_the_whitelist_are_refused(text):
    with pytest.raises(InputError, match="expression"):
        Expression(text)


def test_expressions_never_reach_eval_or_exec(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("eval/exec called")

    monkeypatch.setattr(builtins, "eval", forbidden)
    monkeypatch.setattr(builtins, "exec", forbidden)
    assert Expression("2*t + 1").evaluate(1.0, Z, Z) == 3.0
    assert parse_input("3*lean_rate").evaluate(0.0, Z, [1, 0, 0]) == 3.0


@pytest.mark.parametrize(
    ("text", "expected"),
    [("const:2.5", Constant(2.5)), ("step:time=1,value=2", Step(1.0, 2.0)),
     ("ramp:start=0,slope=0.5,end=4", Ramp(0.0, 0.5, 4.0)),
     ("sine:amplitude=1,frequency=0.5", Sine(1.0, 0.5)),
     ("pulse:amplitude=5,period=2,width=0.1,start=1", PulseTrain(5.0, 2.0, 0.1, 1.0)),
     ("table:0=0;1=2;3=0", PiecewiseLinear((0.0, 1.0, 3.0), (0.0, 2.0, 0.0)))],
)
def test_parse_input_specs(text, expected):
    assert parse_input(text) == expected


@pytest.mark.parametrize(
    ("text", "message"),
    [("step:time=1,valu=2", "allowed keys: time, value, initial"),
     ("sine:amplitude=x,frequency=1", "amplitude = 'x': must be a number"),
     ("pulse:amplitude=1,period=0,width=1", "period = 0.0: must be > 0"),
     ("pulse:amplitude=1,period=1,width=2", "width = 2.0"),
     ("table:1=0;0=1", "strictly increasing"),
     ("ramp:start=2,slope=1,end=1", "end = 1.0: must be later than start"),
     ("const:inf", "must be a finite number")],
)
def test_bad_specs_name_the_field(text, message):
    with pytest.raises(InputError, match=message):
        parse_input(text)


def test_compile_inputs_by_name_and_by_position():
    prog = compile_inputs({"steer": 1.5, "wheel": "step:time=0,value=2"})
    np.testing.assert_array_equal(prog.evaluate(1.0, np.zeros(3), np.zeros(3)), [0.0, 1.5, 2.0])
    prog = compile_inputs([Sine(1, 1), None, "t"])
    np.testing.assert_allclose(prog.evaluate(0.25, np.zeros(3), np.zeros(3)), [1.0, 0.0, 0.25])
    with pytest.raises(InputError, match="unknown joint"):
        compile_inputs({"roll": 1.0})
    with pytest.raises(InputError, match="3 \\(one per joint\\)"):
        compile_inputs([1.0, 2.0])
    with pytest.raises(InputError, match="torques.lean"):
        compile_inputs({"lean": object()})


def _nested(depth: int) -> str:
    """An expression that needs ``depth`` stack slots: t+(t+(t+ … t))."""
    return "t+(" * (depth - 1) + "t" + ")" * (depth - 1)


def test_stack_depth_counts_the_held_torque_a_controlled_run_adds():
    from robi.inputs import STACK_SIZE, eval_program
    from robi.inputs.expression import MAX_DEPTH
    from robi.inputs.machine import program_depth

    deepest = _nested(MAX_DEPTH)
    assert program_depth(_ops(deepest)) == MAX_DEPTH
    for held in (False, True):
        prog = compile_inputs({"steer": deepest}, held=held)
        start, stop = prog.starts[1], prog.starts[2]
        assert program_depth(prog.ops[start:stop]) <= STACK_SIZE
        # the interpreted machine (numpy bounds-checks) on a stack of exactly STACK_SIZE slots
        value = eval_program.py_func(prog.ops, prog.args, start, stop, prog.pool, 0.5,
                                     np.zeros(6), 3, np.zeros(STACK_SIZE))
        assert value == pytest.approx(0.5 * MAX_DEPTH)
    # one slot more is refused when the text is read: before, 64 was accepted and a
    # controlled run wrote its 65th value past the end of the 64-slot stack
    with pytest.raises(InputError, match=f"needs {MAX_DEPTH + 1} stack slots; allowed: at most "
                       f"{MAX_DEPTH}"):
        Expression(_nested(MAX_DEPTH + 1))
    with pytest.raises(InputError, match="needs 64 stack slots"):
        Expression(_nested(64))


def _ops(text: str) -> list[int]:
    from robi.inputs.machine import Builder

    b = Builder()
    Expression(text).emit(b)
    return b.ops


@pytest.mark.parametrize("text, message", [
    ("-" * 341 + "t", "nested 201 levels deep; allowed: at most 200"),  # was RecursionError
    ("-(" * 600 + "t" + ")" * 600, "syntax error: too many nested parentheses"),
    ("9" * 309, "309 digits too large"),                             # was OverflowError
    ("t*" + "9" * 400, "400 digits too large"),
    ("1e999*t", "a number too large for a floating-point number"),  # not "inf digits"
])
def test_short_inputs_that_crashed_the_parser_are_refused_in_words(text, message):
    with pytest.raises(InputError, match=message) as err:
        parse_input(text)
    assert len(str(err.value)) < 1000  # the text is quoted shortened


def test_a_long_unary_chain_within_the_limit_still_works():
    assert Expression("-" * 198 + "t").evaluate(2.0, Z, Z) == 2.0


@pytest.mark.parametrize("held", [False, True])
def test_input_values_short_cuts_are_the_stack_machines_values(held):
    # constants and held constants skip the machine: the same value, bit for bit, compiled and
    # interpreted, and every other program is still the machine's
    from robi.inputs import STACK_SIZE, eval_program, input_value

    prog = compile_inputs({"lean": 0.1 + 0.2, "steer": "0.3*sin(2*t) + lean", "wheel": -7e-17},
                          held=held)
    if held:
        prog.args[prog.slots] = [1e-17, -2.5, 1.0 / 3.0]  # the controller's held torques
    y = np.array([0.2, -0.1, 3.0, 0.5, 0.0, -1.0])
    for t in (0.0, 0.7):
        for i in range(3):
            a, b = prog.starts[i], prog.starts[i + 1]
            ref = eval_program.py_func(prog.ops, prog.args, a, b, prog.pool, t, y, 3,
                                       np.zeros(STACK_SIZE))
            for f in (input_value, input_value.py_func):
                assert f(prog.ops, prog.args, a, b, prog.pool, t, y, 3,
                         np.zeros(STACK_SIZE)) == ref
