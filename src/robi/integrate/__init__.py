"""Model-free numerics: the compiled Runge–Kutta integrator (``rk``), its tableaux, the
sampled-control loop, the run result and the checks every simulate shares."""
