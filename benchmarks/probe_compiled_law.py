"""Can compiled code give the float path's bits? A probe for issue 14's speed target.

    pip install numba          # not a dependency of quad-vtol: this probe only
    python benchmarks/probe_compiled_law.py [--samples 200000]

The benchmark's 1.5x needs the batched control period compiled (docs/performance.md, "What
batching can buy"), and a batch member must still equal its single run bit for bit. This
compiles, with numba, a scalar copy of the paper's INTSM attitude law (eq. 21, 24, the
Gamma terms, the sat switching law: the same operations in the same order as
``quad_vtol.control.intsm`` on Python floats) and compares it with the project's own
functions called on floats, over random errors, rates and gains. Prints numba's import and
compile times, the compiled law's cost per element over a whole array, the float path's per
call, and how many of the samples differ in any bit (0 is what a compiled batch needs).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from quad_vtol.control import intsm


def float_law(e1: float, e2: float, rate: float, accel_d: float, alpha: float, r: float,
              beta: float, pq: float, ks: float, width: float, d_hat: float, inertia: float,
              damping: float) -> float:
    """The torque of one axis through the project's own functions on Python floats."""
    s, g1, g2, _ = intsm.sliding_terms(e1, e2, alpha, r, beta, pq)
    switching = intsm.switching_term(s, ks, "sat", width)
    return intsm.torque(rate, accel_d, g1, g2, switching, d_hat, inertia, damping)


def scalar_law(e1: float, e2: float, rate: float, accel_d: float, alpha: float, r: float,
               beta: float, pq: float, ks: float, width: float, d_hat: float, inertia: float,
               damping: float) -> float:
    """The same law written once on scalars (what numba compiles), operation for
    operation as intsm.sliding_terms, switching_term('sat') and torque."""
    abs1, abs2 = abs(e1), abs(e2)
    sign2 = float((e2 > 0.0) - (e2 < 0.0))
    abs1_r = math.pow(abs1, r)
    abs2_pq1 = math.pow(abs2, pq - 1.0)
    s = e1 + e1 * abs1_r / alpha + sign2 * abs2 * abs2_pq1 / beta
    gamma1 = 1.0 + (r + 1.0) / alpha * abs1_r
    gamma2 = beta / pq * sign2 * math.pow(abs2, 2.0 - pq)
    x = s / width
    switching = ks * (-1.0 if x < -1.0 else 1.0 if x > 1.0 else x)
    return damping * rate + inertia * (accel_d - gamma1 * gamma2) - switching - d_hat


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=200_000)
    args = parser.parse_args()
    t0 = time.perf_counter()
    try:
        import numba
    except ImportError:
        raise SystemExit("this probe needs numba: pip install numba") from None
    print(f"numba {numba.__version__}: import {time.perf_counter() - t0:.2f} s")
    compiled = numba.njit(scalar_law)

    @numba.njit
    def over_array(columns: np.ndarray, out: np.ndarray) -> None:
        for i in range(out.size):
            out[i] = compiled(columns[0, i], columns[1, i], columns[2, i], columns[3, i],
                              columns[4, i], columns[5, i], columns[6, i], columns[7, i],
                              columns[8, i], columns[9, i], columns[10, i], columns[11, i],
                              columns[12, i])

    rng = np.random.default_rng(14)
    n = args.samples
    columns = np.stack([rng.normal(0.0, 0.3, n), rng.normal(0.0, 2.0, n),
                        rng.normal(0.0, 1.0, n), rng.normal(0.0, 5.0, n),
                        rng.uniform(0.5, 4.0, n), rng.uniform(1.0, 6.0, n),
                        rng.uniform(0.5, 2.0, n), np.full(n, 5.0 / 3.0),
                        rng.uniform(0.05, 3.0, n), rng.uniform(0.01, 0.2, n),
                        rng.normal(0.0, 0.1, n), rng.uniform(0.02, 0.2, n),
                        rng.uniform(0.0, 0.01, n)])
    out = np.empty(n)
    t0 = time.perf_counter()
    over_array(np.ascontiguousarray(columns[:, :2]), out[:2])   # the same array layout
    print(f"compile: {time.perf_counter() - t0:.2f} s")
    t0 = time.perf_counter()
    over_array(columns, out)
    print(f"compiled law: {(time.perf_counter() - t0) / n * 1e9:.0f} ns per element")
    rows = columns.T.tolist()
    t0 = time.perf_counter()
    want = [float_law(*row) for row in rows]
    print(f"float path (the project's functions): {(time.perf_counter() - t0) / n * 1e9:.0f} "
          "ns per call")
    differ = int(np.count_nonzero(np.array(want) != out))
    print(f"samples that differ in any bit: {differ} of {n}")


if __name__ == "__main__":
    main()
