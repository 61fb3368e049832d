"""Points in the unit hypercube for the distribution axes, reproducible from a seed.

``sample_unit(method, n, d, seed)`` returns an ``(n, d)`` array of numbers in (0, 1);
each axis maps its column through its inverse CDF (:meth:`Axis.ppf`), so Monte Carlo and
Latin hypercube sampling work for every distribution, truncated ones included.

* ``monte_carlo``: independent uniform draws (numpy's PCG64 generator seeded with
  ``seed``), row by row;
* ``latin_hypercube``: each column is cut into ``n`` equal strata, one point per stratum
  (uniform within it), the strata shuffled independently per column — every marginal is
  covered evenly with far fewer runs than plain Monte Carlo needs.

The same seed, method, ``n`` and ``d`` give the same array on every machine (numpy's
``Generator`` streams are stable across platforms).
"""

from __future__ import annotations

import numpy as np

__all__ = ["sample_unit"]

# (0, 1) open: the inverse CDF of an unbounded distribution is infinite at 0 and 1
_EPS = np.finfo(float).eps


def sample_unit(method: str, n: int, d: int, seed: int) -> np.ndarray:
    rng = np.random.Generator(np.random.PCG64(int(seed)))
    if method == "monte_carlo":
        u = rng.random((n, d))
    elif method == "latin_hypercube":
        u = np.empty((n, d))
        for j in range(d):
            strata = rng.permutation(n)
            u[:, j] = (strata + rng.random(n)) / n
    else:
        raise ValueError(f"no sampling of distributions with method {method!r}")
    return np.clip(u, _EPS, 1 - _EPS)
