"""Optimal manoeuvres: a 5 s single lane change (3 m) at 5 m/s of the benchmark bicycle with the
reference problem's leaning rider (9 coordinates), steer and hip torque, by
``robi.optimal.lane_change`` (Hermite-Simpson collocation, the equations mapped over the nodes)
beside CasADi driven the plain way on the same problem: the Opti stack, the same equations and
constraints written node by node, the same start. Iterations, wall time and the cost of each;
then the reference problem's convergence table (the benchmark bicycle, steer torque only, 3 m in
4 s). Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_optimal.py``.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from robi.models import model_of
from robi.optimal import lane_change
from robi.optimal.collocation import _guess
from robi.optimal.equations import equations_of
from robi.whipple.linear import UpperBodyParameters, benchmark_parameters
from robi.whipple.measured import measured_bicycle
from robi.whipple.model import WhippleModel

RIDER = UpperBodyParameters(mU=51.0, xU=0.35, zU=-1.1, IUxx=2.0, IUyy=2.2, IUzz=0.8, IUxz=0.3,
                            zh=-0.8, k=200.0, c=20.0)


def plain_opti(model, nodes: int, duration: float, speed: float, offset: float,
               actuators: tuple[str, ...]) -> tuple[float, int, float]:
    """The same problem in CasADi's Opti stack, node by node: (cost, iterations, seconds)."""
    eq = equations_of(model)
    names, state = list(model.actuators), list(model.state)
    opti = ca.Opti()
    N = nodes - 1
    dt = duration / N
    X, Xm = opti.variable(eq.nx, nodes), opti.variable(eq.nx, N)
    P, Pm = opti.variable(1, nodes), opti.variable(1, N)
    U = opti.variable(len(actuators), nodes)

    def torques(u):
        return ca.vertcat(*[u[actuators.index(a)] if a in actuators else 0 for a in names])

    cost = 0
    for k in range(N):
        fk = eq.rates(X[:, k], P[k], torques(U[:, k]))
        fk1 = eq.rates(X[:, k + 1], P[k + 1], torques(U[:, k + 1]))
        fm = eq.rates(Xm[:, k], Pm[k], torques((U[:, k] + U[:, k + 1]) / 2))
        opti.subject_to(Xm[:, k] == (X[:, k] + X[:, k + 1]) / 2 + dt / 8 * (fk - fk1))
        opti.subject_to(X[:, k + 1] == X[:, k] + dt / 6 * (fk + 4 * fm + fk1))
        opti.subject_to(eq.pitch(Xm[:, k], Pm[k]) == 0)
        cost += dt / 3 * ca.sumsqr(ca.vertcat(U[:, k], U[:, k + 1])) + dt / 3 * ca.dot(
            U[:, k], U[:, k + 1])
    for k in range(nodes):
        opti.subject_to(eq.pitch(X[:, k], P[k]) == 0)
    opti.subject_to(X[:, 0] == np.array(model.initial_state(speed, 0.0, 0.0, 0.0, 0.0)))
    for name, value in (("y_rear", offset), ("yaw", 0), ("lean", 0), ("steer", 0),
                        ("lean_rate", 0), ("steer_rate", 0)):
        opti.subject_to(X[state.index(name), -1] == value)
    opti.minimize(cost)
    t = np.linspace(0.0, duration, nodes)
    x0 = _guess(model, eq, t, speed, offset, actuators, None)
    nx, na = eq.nx, len(actuators)
    Xg = x0[: nx * nodes].reshape((nodes, nx)).T
    opti.set_initial(X, Xg)
    opti.set_initial(Xm, (Xg[:, 1:] + Xg[:, :-1]) / 2)
    opti.set_initial(P, x0[nx * nodes: (nx + 1) * nodes])
    opti.set_initial(Pm, np.full(N, float(model.dynamics.nominal_pitch)))
    opti.set_initial(U, np.zeros((na, nodes)))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "tol": 1e-10, "sb": "yes"})
    started = time.perf_counter()
    sol = opti.solve()
    return float(sol.value(cost)), int(sol.stats()["iter_count"]), time.perf_counter() - started


def main() -> None:
    leaning = WhippleModel(benchmark_parameters(), rider=RIDER)
    acts = ("steer", "rider_lean")
    lane_change(leaning, duration=5.0, actuators=acts, nodes=21)  # the equations made once
    started = time.perf_counter()
    ours = lane_change(leaning, duration=5.0, actuators=acts, nodes=101)
    t_ours = time.perf_counter() - started
    started = time.perf_counter()
    cost, iters, t_solve = plain_opti(leaning, 101, 5.0, 5.0, 3.0, acts)
    t_plain = time.perf_counter() - started
    print("a 5 s lane change (3 m) at 5 m/s, 9 coordinates, steer and hip, 101 nodes "
          "(Hermite-Simpson)")
    print(f"  robi.optimal.lane_change     {t_ours:6.2f} s  ({ours.iterations} iterations, "
          f"solve {ours.solve_time:.2f} s, J = {ours.cost:.6f} N² m² s)")
    print(f"  CasADi Opti, node by node    {t_plain:6.2f} s  ({iters} iterations, solve "
          f"{t_solve:.2f} s, J = {cost:.6f} N² m² s)")
    print(f"  ratio {t_plain / t_ours:.1f}x")
    bench = model_of(measured_bicycle("Benchmark"), "whipple")
    print("the reference problem (benchmark bicycle, 3 m in 4 s from 5 m/s, steer torque only):")
    print(f"  {'nodes':>5} {'J N² m² s':>12} {'peak |T| N m':>12} {'v end m/s':>10} "
          f"{'replay':>9} {'violation':>9} {'iters':>5} {'solve s':>7}")
    for nodes in (21, 41, 81, 161):
        r = lane_change(bench, nodes=nodes)
        run, error = r.replay()
        print(f"  {nodes:5d} {r.cost:12.7f} {np.abs(r.torques[:, 1]).max():12.5f} "
              f"{float(np.asarray(r.run().speed)[-1]):10.6f} {error:9.2e} {r.violation:9.1e} "
              f"{r.iterations:5d} {r.solve_time:7.2f}")


if __name__ == "__main__":
    main()
