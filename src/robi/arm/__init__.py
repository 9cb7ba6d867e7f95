"""ROBI, the thesis' bicycle as a robot arm.

The textbook Lagrange–Euler chain (``chain``), the compiled RNEA/CRBA kernels (``kernels``), the
generated closed form (``_kernel``), the model (``model``), its linearisation (``linearise``),
simulate, and the Pinocchio bridge.
"""
