"""The near-wall pressure correction's switch: off, the source model of docs/walls.md is
run exactly as before the correction was generalised (state bit for bit on the CPU).

Taichi's CPU backend compiles for the host's instruction set (AVX2, AVX-512, ...), which
changes the rounding: the hashes hold on a CPU of the kind that took them. On another,
the states' statistics (per component the mean and the rms over the elements) must agree
with those stored, within STATS_TOL of their largest: 10x what a change of rounding alone
gives (Taichi's fast_math off: x 2.7e-8, v 3.1e-5, rho 1.3e-7 at most over the six cases),
a sixth or less of what switching the correction on gives where it acts in 40 steps (dam
break, floating box, paddle: x 1.9e-6, v 2.5e-2, rho 1.0e-5 at least)."""

import json

import numpy as np
import pytest

from model_fingerprint import CASES, REFERENCE, fingerprint

STATS_TOL = {"x": 3e-7, "v": 3e-4, "rho": 1.5e-6}
FORCE_TOL_OTHER_CPU = 5e-3  # of the largest component: rounding alone (fast_math off) gave up to 2.6e-3

pytestmark = pytest.mark.validation  # six builds and 40 steps each: ~60 s


@pytest.mark.parametrize("name", sorted(CASES))
def test_switch_off_reproduces_the_source_model(name):
    """Positions, velocities and densities after 40 steps hash to the values taken before
    the change (tests/data/correction_off_fingerprints.json); the wall forces, sums of
    atomic adds whose order varies from run to run, agree to 1e-5."""
    ref = json.loads(REFERENCE.read_text())[name]
    got = fingerprint(*CASES[name])
    same_cpu = all(got[key] == ref[key] for key in ("x", "v", "rho"))
    if not same_cpu:  # another instruction set: the statistics instead of the bytes
        for key, tol in STATS_TOL.items():
            want, have = np.asarray(ref["stats"][key]), np.asarray(got["stats"][key])
            assert np.abs(have - want).max() <= tol * np.abs(want).max(), (key, have, want)
    if same_cpu:
        assert got["time"] == ref["time"]
    else:  # the sum of 40 adaptive steps, rounded differently: measured 6e-9, 3e-8 relative
        assert got["time"] == pytest.approx(ref["time"], rel=1e-6)
    rtol = 1e-5 if same_cpu else FORCE_TOL_OTHER_CPU
    for wall, force in ref["wall_forces"].items():
        np.testing.assert_allclose(got["wall_forces"][wall], force, rtol=rtol, atol=rtol * np.abs(force).max())
