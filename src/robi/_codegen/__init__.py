"""The code generators (sympy): each derives a model's equations and prints them as numba code.

``python -m robi._codegen`` rewrites every generated module; tests hold the committed files equal
to what the generators write. Nothing in the package imports this at run time.
"""
