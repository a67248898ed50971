"""The near-wall pressure correction's switch: off, the source model of docs/walls.md is
run exactly as before the correction was generalised (state bit for bit on the CPU)."""

import json

import numpy as np
import pytest

from model_fingerprint import CASES, REFERENCE, fingerprint

pytestmark = pytest.mark.validation  # six builds and 40 steps each: ~60 s


@pytest.mark.parametrize("name", sorted(CASES))
def test_switch_off_reproduces_the_source_model(name):
    """Positions, velocities and densities after 40 steps hash to the values taken before
    the change (tests/data/correction_off_fingerprints.json); the wall forces, sums of
    atomic adds whose order varies from run to run, agree to 1e-5."""
    ref = json.loads(REFERENCE.read_text())[name]
    got = fingerprint(*CASES[name])
    for key in ("x", "v", "rho"):
        assert got[key] == ref[key], key
    assert got["time"] == ref["time"]
    for wall, force in ref["wall_forces"].items():
        np.testing.assert_allclose(got["wall_forces"][wall], force, rtol=1e-5, atol=1e-5 * np.abs(force).max())
