"""Small numpy helpers shared by the frame writer, the renderer and the live viewer.

No Taichi, no pyvista: :mod:`taichi_sph.output`, :mod:`taichi_sph.render` and
:mod:`taichi_sph.viewer` all import it.
"""

from __future__ import annotations

import numpy as np

PERCENTILES = (1.0, 99.0)  # the robust colour range: a few splashing elements do not wash the colours out


def pad3(a, dtype=None) -> np.ndarray:
    """(N, 2) -> (N, 3) with a zero z column; anything else unchanged. The dtype is kept
    (float32 stays float32) unless `dtype` is given."""
    a = np.asarray(a, dtype)
    if a.ndim == 2 and a.shape[1] == 2:
        return np.concatenate([a, np.zeros((len(a), 1), a.dtype)], axis=1)
    return a


def percentile_range(values, q=PERCENTILES) -> tuple[float, float] | None:
    """(lo, hi): the q[0]-th and q[1]-th percentiles of the finite values; None when none is finite."""
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    lo, hi = (float(x) for x in np.percentile(v, q))
    return lo, hi
