"""Linear Whipple eigenvalues at 10,000 speeds: ROBI (vectorised) beside BicycleParameters.

Both start from the published benchmark parameters (Meijaard et al. 2007). BicycleParameters'
``Bicycle.eig`` builds M, C1, K0, K2 with ``benchmark_par_to_canonical`` and loops over speeds
with ``ab_matrix`` and ``numpy.linalg.eig``; the peer below runs exactly those calls (its
``Bicycle`` object needs data files, whose Benchmark set is rounded).
Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_whipple_linear.py``.
"""

from __future__ import annotations

import numpy as np

from robi.whipple import LinearWhipple, benchmark_parameters
from timing import median_time

SPEEDS = np.linspace(0.0, 10.0, 10_000)


def main() -> None:
    par = benchmark_parameters()

    def ours():
        return LinearWhipple(par).eigenvalues(SPEEDS)  # includes building the matrices

    t_ours, ev = median_time(ours, 21)
    print(f"linear Whipple eigenvalues at {SPEEDS.size} speeds (benchmark bicycle)")
    print(f"  robi (vectorised)            {t_ours * 1e3:8.2f} ms  (median of 21)")
    try:
        from bicycleparameters import bicycle as bpb
    except ImportError:
        print("  bicycleparameters not installed: pip install bicycleparameters")
        return
    p = par.model_dump()

    def peer():
        M, C1, K0, K2 = bpb.benchmark_par_to_canonical(p)
        out = np.zeros((SPEEDS.size, 4), dtype=complex)
        for i, v in enumerate(SPEEDS):
            A, _ = bpb.ab_matrix(M, C1, K0, K2, v, p["g"])
            out[i] = np.linalg.eig(A)[0]
        return out

    t_peer, ev_peer = median_time(peer, 3)
    same = all(np.min(np.abs(ev_peer[k][:, None] - ev[k][None, :]), axis=1).max() < 1e-9
               for k in range(0, SPEEDS.size, 97))
    print(f"  bicycleparameters (loop)     {t_peer * 1e3:8.2f} ms  (median of 3)")
    print(f"  ratio: {t_peer / t_ours:.1f}x; same eigenvalues: {same}")


if __name__ == "__main__":
    main()
