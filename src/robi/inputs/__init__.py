"""The torque-input language: numbers, input kinds and safe expressions of time and state,
compiled to one small stack machine that runs inside the integrator (never ``eval``)."""

from robi.inputs.language import (
    JOINT_NAMES,
    STACK_SIZE,
    Constant,
    Expression,
    Input,
    InputError,
    InputProgram,
    PiecewiseLinear,
    PulseTrain,
    Ramp,
    Sine,
    Step,
    compile_inputs,
    eval_program,
    parse_input,
)

__all__ = ["JOINT_NAMES", "STACK_SIZE", "Constant", "Expression", "Input", "InputError",
           "InputProgram", "PiecewiseLinear", "PulseTrain", "Ramp", "Sine", "Step",
           "compile_inputs", "eval_program", "parse_input"]
