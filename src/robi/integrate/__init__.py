"""Model-free numerics.

The compiled Runge–Kutta integrator (``rk``), its tableaux, the sampled-control loop
(``sampled``), the run result (``result``) and the checks every simulate and every plug-in
model shares (``checks``: public, for models registered outside the package).
"""
