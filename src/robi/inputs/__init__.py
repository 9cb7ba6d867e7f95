"""The torque-input language.

Numbers, input kinds and safe expressions of time and state, compiled to one small stack machine
that runs inside the integrator (never ``eval``).

Every input kind — constant, step, ramp, sine, pulse train, piecewise-linear table and an
arithmetic expression of ``t`` and the state — compiles to the same postfix program, evaluated by
one numba function inside the integrator's right-hand side. Expressions are read with Python's
:mod:`ast` *parser* only (nothing is ever evaluated by Python): each node is checked against a
whitelist and translated to the stack machine, so user text can never run code.

Units: t in s; angles in rad; rates in rad/s; torques in N m; frequencies in Hz.

Variables an expression may use: ``t``, ``lean``, ``steer``, ``wheel`` (angles, rad),
``lean_rate``, ``steer_rate``, ``wheel_rate`` (= ``omega``) (rad/s), and ``pi``, ``e``.
Functions: sin cos tan asin acos atan atan2 sinh cosh tanh exp log log10 sqrt abs sign floor
ceil min max clip heaviside where mod hypot. Operators: + − * / ** %, comparisons (1.0 true,
0.0 false), ``a if cond else b``.

>>> Expression("2*sin(pi*t) - 3*lean_rate").evaluate(0.5, [0, 0, 0], [1, 0, 0])
-1.0
"""

from robi.inputs.expression import Expression
from robi.inputs.kinds import Constant, Input, PiecewiseLinear, PulseTrain, Ramp, Sine, Step
from robi.inputs.machine import STACK_SIZE, InputError, eval_program, input_value
from robi.inputs.program import ACTUATORS, InputProgram, compile_inputs, parse_input

__all__ = ["ACTUATORS", "STACK_SIZE", "Constant", "Expression", "Input", "InputError",
           "InputProgram", "PiecewiseLinear", "PulseTrain", "Ramp", "Sine", "Step",
           "compile_inputs", "eval_program", "input_value", "parse_input"]
