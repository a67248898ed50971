"""Small numpy helpers shared by the frame writer, the renderer and the live viewer.

No Taichi, no pyvista: :mod:`taichi_sph.output`, :mod:`taichi_sph.render` and
:mod:`taichi_sph.viewer` all import it.
"""

from __future__ import annotations

import numpy as np

OPENING_COLORS = {"inlet": (0.1, 0.65, 0.2), "outlet": (0.85, 0.2, 0.15)}  # RGB of the inlets' and outlets' edges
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


NICE_STEPS = (0.2, 0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0, 20.0, 25.0, 50.0)  # tick spacings, x 10^k


def nice_ticks(lo: float, hi: float, target: int = 5) -> np.ndarray:
    """Round tick values within [lo, hi] for a colour bar: multiples of 1, 2, 2.5 or 5 x 10^k,
    the spacing that gives the count nearest `target` (at least 2 ticks where the range allows),
    e.g. (0, 6.53) -> 0, 2, 4, 6 ... and never outside the range."""
    lo, hi = float(lo), float(hi)
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo:
        return np.array([lo]) if np.isfinite(lo) else np.zeros(0)
    raw = (hi - lo) / max(1, target - 1)
    decade = 10.0 ** np.floor(np.log10(raw))
    best = None
    for m in NICE_STEPS:
        step = m * decade
        first = np.ceil(lo / step - 1e-9) * step
        count = int(np.floor((hi - first) / step + 1e-9)) + 1
        if count < 2:
            continue
        score = abs(count - target)
        if best is None or score < best[0]:
            best = (score, step, first, count)
    if best is None:
        return np.array([lo, hi])
    _, step, first, count = best
    ticks = first + step * np.arange(count)
    ticks = np.clip(np.round(ticks / step) * step, lo, hi)  # no 0.30000000000000004, no 9.999e-06 < lo
    return np.where(np.abs(ticks) < 1e-12 * step, 0.0, ticks)
