"""Prescribed wall motion (taichi_sph.walls.motion): poses, velocity fields, reference points,
tables and config errors. numpy only, no Taichi."""

import math
import subprocess
import sys

import numpy as np
import pytest

from taichi_sph.config import CaseError
from taichi_sph.walls.motion import Motion

SRC = "case.toml"
WALL = "paddle"

FD_H = 1e-6       # central-difference step [s]
FD_TOL = 1e-6     # |dx/dt - v| [m/s] allowed (the FD error here is ~1e-9)
EXACT = 1e-12     # round-off tolerance for closed-form values


def make(cfg, dim=2, base_dir=None):
    return Motion.from_config(cfg, dim, base_dir, SRC, WALL)


def error(cfg, dim=2, base_dir=None) -> str:
    with pytest.raises(CaseError) as exc:
        make(cfg, dim, base_dir)
    msg = str(exc.value)
    assert "\n" not in msg, msg
    assert msg.startswith(f"{SRC}: [[walls]] '{WALL}' motion"), msg
    return msg


def write(tmp_path, name, text):
    (tmp_path / name).write_text(text)
    return name


def rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


TABLE_2D = """# paddle motion
# time [s], x [m], y [m], angle [deg]
time, x, y, angle
0.0, 0.0, 0.0, 0.0
0.5, 0.1, -0.05, 20.0
1.0, 0.3, 0.0, -10.0
2.0, 0.2, 0.1, 5.0
"""

TABLE_3D = """time [s], x [m], y [m], z [m], rx [deg], ry [deg], rz [deg]
0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
0.4, 0.1, 0.0, -0.1, 30.0, 10.0, -20.0
1.0, 0.2, 0.3, 0.0, 10.0, 60.0, 40.0
"""


def motions(tmp_path):
    """One motion of each kind, with the times (away from table knots) to check them at."""
    write(tmp_path, "t2.csv", TABLE_2D)
    write(tmp_path, "t3.csv", TABLE_3D)
    times = [0.13, 0.37, 0.71, 1.42, 1.9]
    return {
        "translation": (make({"type": "translation", "velocity": [0.4, -0.2]}), times),
        "rotation_2d": (make({"type": "rotation", "center": [0.3, -0.1], "angular_velocity": 2.5}), times),
        "rotation_3d_tilted": (make({"type": "rotation", "center": [0.1, 0.2, -0.3], "axis": [1.0, 2.0, 2.0],
                                     "angular_velocity": -1.7}, dim=3), times),
        "oscillation": (make({"type": "oscillation", "amplitude": 0.05, "frequency": 1.3,
                              "direction": [1.0, 1.0], "phase": 30.0, "center": [0.2, 0.1]}), times),
        "table_2d": (make({"type": "table", "file": "t2.csv", "center": [0.5, 0.2]}, base_dir=tmp_path), times),
        "table_3d": (make({"type": "table", "file": "t3.csv", "center": [0.1, -0.2, 0.3]}, dim=3,
                          base_dir=tmp_path), [0.13, 0.37, 0.71, 0.93]),
        "rotation_2d_late_start": (make({"type": "rotation", "center": [0.0, 0.0], "angular_velocity": 1.0,
                                         "start_time": 0.5}), times),
    }


@pytest.mark.parametrize("name", ["translation", "rotation_2d", "rotation_3d_tilted", "oscillation",
                                  "table_2d", "table_3d", "rotation_2d_late_start"])
def test_velocity_field_is_the_time_derivative_of_the_pose(tmp_path, name):
    """d/dt (rot(t) x0 + trans(t)) == lin + spin @ x(t), by central differences (h = 1e-6 s),
    for material points inside and outside the wall: within 1e-6 m/s."""
    m, times = motions(tmp_path)[name]
    rng = np.random.default_rng(1)
    x0s = rng.uniform(-1.0, 1.0, size=(6, m.dim))
    for t in times:
        rot, trans = m.pose(t)
        lin, spin = m.velocity_field(t)
        assert rot.shape == (m.dim, m.dim) and trans.shape == (m.dim,)
        assert lin.shape == (m.dim,) and spin.shape == (m.dim, m.dim)
        np.testing.assert_allclose(spin, -spin.T, atol=EXACT)  # skew
        rp, tp = m.pose(t + FD_H)
        rm, tm = m.pose(t - FD_H)
        for x0 in x0s:
            x = rot @ x0 + trans
            fd = ((rp @ x0 + tp) - (rm @ x0 + tm)) / (2 * FD_H)
            np.testing.assert_allclose(lin + spin @ x, fd, atol=FD_TOL, rtol=0)


def test_static():
    for dim in (2, 3):
        m = Motion.static(dim)
        for t in (0.0, 1.0, 7.5):
            rot, trans = m.pose(t)
            lin, spin = m.velocity_field(t)
            np.testing.assert_array_equal(rot, np.eye(dim))
            np.testing.assert_array_equal(trans, np.zeros(dim))
            np.testing.assert_array_equal(lin, np.zeros(dim))
            np.testing.assert_array_equal(spin, np.zeros((dim, dim)))
            np.testing.assert_array_equal(m.reference_point(t), np.zeros(dim))
        assert m.max_speed([0.0] * dim, [1.0] * dim) == 0.0
        assert not m.moving


def test_translation():
    m = make({"type": "translation", "velocity": [0.4, -0.2], "center": [1.0, 2.0]})
    rot, trans = m.pose(2.5)
    np.testing.assert_allclose(rot, np.eye(2), atol=0)
    np.testing.assert_allclose(trans, [1.0, -0.5], atol=EXACT)
    lin, spin = m.velocity_field(2.5)
    np.testing.assert_allclose(lin, [0.4, -0.2], atol=EXACT)
    np.testing.assert_allclose(spin, 0.0, atol=0)
    # the reference point is the center carried along: (1, 2) + (1, -0.5)
    np.testing.assert_allclose(m.reference_point(2.5), [2.0, 1.5], atol=EXACT)
    assert m.max_speed([0, 0], [1, 1]) == pytest.approx(math.hypot(0.4, 0.2), rel=1e-12)
    # without a center: the origin moved with the wall
    m = make({"type": "translation", "velocity": [0.0, 0.0, 3.0]}, dim=3)
    np.testing.assert_allclose(m.reference_point(0.5), [0.0, 0.0, 1.5], atol=EXACT)


@pytest.mark.parametrize("dim", [2, 3])
def test_rotation_orthonormal_center_fixed_speed(dim):
    c = [0.3, -0.1] if dim == 2 else [0.3, -0.1, 0.4]
    cfg = {"type": "rotation", "center": c, "angular_velocity": 2.0}
    if dim == 3:
        cfg["axis"] = [0.0, 3.0, 4.0]  # tilted, not normalised
    m = make(cfg, dim=dim)
    axis = np.array([0.0, 0.0, 1.0]) if dim == 2 else np.array([0.0, 0.6, 0.8])
    c = np.array(c)
    for t in (0.0, 0.3, 1.1, 4.0):
        rot, trans = m.pose(t)
        np.testing.assert_allclose(rot @ rot.T, np.eye(dim), atol=1e-14)
        assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-14)
        np.testing.assert_allclose(rot @ c + trans, c, atol=1e-14)          # the center stays
        np.testing.assert_allclose(m.reference_point(t), c, atol=1e-14)     # and so does the reference
        lin, spin = m.velocity_field(t)
        np.testing.assert_allclose(lin + spin @ c, 0.0, atol=1e-14)         # at rest on the axis
        # a point at distance r = 0.5 from the axis moves at omega r = 1.0 m/s, perpendicular to r
        u = np.array([1.0, 0.0]) if dim == 2 else np.cross(axis, [1.0, 0.0, 0.0])
        r = 0.5 * u / np.linalg.norm(u)
        assert np.linalg.norm(r) == pytest.approx(0.5, rel=1e-14)
        v = lin + spin @ (c + r)
        assert np.linalg.norm(v) == pytest.approx(1.0, rel=1e-13)
        assert abs(v @ r) < 1e-14
        if dim == 3:
            assert abs(v @ axis) < 1e-14
            # the rotation angle is omega t about the axis: trace = 1 + 2 cos(omega t)
            assert np.trace(rot) == pytest.approx(1.0 + 2.0 * math.cos(2.0 * t), abs=1e-14)
            np.testing.assert_allclose(rot @ axis, axis, atol=1e-14)
    # box bound: the farthest corner of [0,1]^D from the axis
    lo, hi = [0.0] * dim, [1.0] * dim
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * dim)).reshape(dim, -1).T
    dist = [np.linalg.norm(np.cross(axis, x - c)) if dim == 3 else np.linalg.norm(x - c) for x in corners]
    assert m.max_speed(lo, hi) == pytest.approx(2.0 * max(dist), rel=1e-12)


def test_rotation_2d_counter_clockwise_and_axis_sign():
    m = make({"type": "rotation", "center": [1.0, 1.0], "angular_velocity": math.pi / 2})
    rot, trans = m.pose(1.0)  # quarter turn counter-clockwise
    np.testing.assert_allclose(rot @ np.array([2.0, 1.0]) + trans, [1.0, 2.0], atol=1e-14)
    lin, spin = m.velocity_field(0.0)
    np.testing.assert_allclose(spin, math.pi / 2 * np.array([[0, -1], [1, 0]]), atol=EXACT)
    np.testing.assert_allclose(lin + spin @ np.array([2.0, 1.0]), [0.0, math.pi / 2], atol=EXACT)
    # axis [0, 0, -1]: clockwise
    m = make({"type": "rotation", "center": [1.0, 1.0], "angular_velocity": math.pi / 2, "axis": [0, 0, -1]})
    rot, trans = m.pose(1.0)
    np.testing.assert_allclose(rot @ np.array([2.0, 1.0]) + trans, [1.0, 0.0], atol=1e-14)


def test_rotation_3d_right_handed():
    m = make({"type": "rotation", "center": [0.0, 0.0, 0.0], "angular_velocity": math.pi / 2}, dim=3)
    rot, trans = m.pose(1.0)  # about +z by default: x -> y
    np.testing.assert_allclose(rot @ [1.0, 0.0, 0.0] + trans, [0.0, 1.0, 0.0], atol=1e-15)
    m = make({"type": "rotation", "center": [0.0, 0.0, 0.0], "axis": [1, 0, 0], "angular_velocity": 1.0}, dim=3)
    lin, spin = m.velocity_field(0.3)
    np.testing.assert_allclose(lin + spin @ np.array([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0], atol=EXACT)  # x cross y = z


def test_oscillation_amplitude_period_velocity():
    A, f = 0.05, 2.0
    m = make({"type": "oscillation", "amplitude": A, "frequency": f, "direction": [3.0, 4.0]})
    e = np.array([0.6, 0.8])
    ts = np.linspace(0.0, 1.0 / f, 2001)
    disp = np.array([m.pose(t)[1] for t in ts])
    vel = np.array([m.velocity_field(t)[0] for t in ts])
    # along the normalised direction only
    np.testing.assert_allclose(disp - np.outer(disp @ e, e), 0.0, atol=1e-15)
    assert np.max(np.abs(disp @ e)) == pytest.approx(A, rel=1e-6)
    assert np.max(np.abs(vel @ e)) == pytest.approx(2 * math.pi * f * A, rel=1e-6)
    # period 1/f; quarter period at the crest
    for t in (0.1, 0.33, 0.77):
        np.testing.assert_allclose(m.pose(t + 1 / f)[1], m.pose(t)[1], atol=1e-15)
    np.testing.assert_allclose(m.pose(0.25 / f)[1], A * e, atol=1e-15)
    np.testing.assert_allclose(m.pose(0.0)[1], 0.0, atol=1e-15)
    assert m.max_speed([0, 0], [1, 1]) == pytest.approx(2 * math.pi * f * A, rel=1e-12)
    # phase 90 deg: at the crest at t = 0, at rest there
    m = make({"type": "oscillation", "amplitude": A, "frequency": f, "direction": [0.0, 1.0], "phase": 90})
    np.testing.assert_allclose(m.pose(0.0)[1], [0.0, A], atol=1e-15)
    np.testing.assert_allclose(m.velocity_field(0.0)[0], 0.0, atol=1e-15)
    # the reference point follows the displacement (from the center, or from the origin)
    m = make({"type": "oscillation", "amplitude": A, "frequency": f, "direction": [1.0, 0.0], "center": [1, 1]})
    np.testing.assert_allclose(m.reference_point(0.125), [1.0 + A, 1.0], atol=1e-15)
    m = make({"type": "oscillation", "amplitude": A, "frequency": f, "direction": [1.0, 0.0]})
    np.testing.assert_allclose(m.reference_point(0.125), [A, 0.0], atol=1e-15)


def table_rows(text):
    rows = [r for r in text.splitlines()[1:] if r and not r.startswith("#") and not r.startswith("time")]
    return np.array([[float(c) for c in r.split(",")] for r in rows])


def test_table_2d_knots_hold_and_reference(tmp_path):
    write(tmp_path, "t2.csv", TABLE_2D)
    c = np.array([0.5, 0.2])
    m = make({"type": "table", "file": "t2.csv", "center": c.tolist()}, base_dir=tmp_path)
    rows = table_rows(TABLE_2D)
    for t, x, y, ang in rows:
        rot, trans = m.pose(t)
        R = np.array([[math.cos(math.radians(ang)), -math.sin(math.radians(ang))],
                      [math.sin(math.radians(ang)), math.cos(math.radians(ang))]])
        np.testing.assert_allclose(rot, R, atol=1e-15)
        np.testing.assert_allclose(trans, c - R @ c + [x, y], atol=1e-15)
        np.testing.assert_allclose(m.reference_point(t), c + [x, y], atol=1e-15)
    # between knots: halfway displacement and angle, velocity = slope of the segment
    rot, trans = m.pose(0.75)
    ang = math.radians(5.0)
    np.testing.assert_allclose(rot, [[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]], atol=1e-15)
    np.testing.assert_allclose(m.reference_point(0.75), c + [0.2, -0.025], atol=1e-15)
    lin, spin = m.velocity_field(0.75)
    omega = math.radians(-30.0) / 0.5
    np.testing.assert_allclose(spin, omega * np.array([[0, -1], [1, 0]]), atol=1e-14)
    np.testing.assert_allclose(lin + spin @ (c + [0.2, -0.025]), [0.4, 0.1], atol=1e-14)  # the center moves at d'
    # hold before the first and after the last row, with zero velocity
    m_late = make({"type": "table", "file": "t2.csv", "start_time": 1.0}, base_dir=tmp_path)
    for mm, t, row in ((m, 5.0, rows[-1]), (m, 2.0, rows[-1]), (m_late, 0.4, rows[0]), (m_late, 3.0, rows[-1])):
        rot, trans = mm.pose(t)
        assert math.degrees(math.atan2(rot[1, 0], rot[0, 0])) == pytest.approx(row[3], abs=1e-12)
        lin, spin = mm.velocity_field(t)
        np.testing.assert_array_equal(lin, 0.0)
        np.testing.assert_array_equal(spin, 0.0)
    # start_time shifts the clock: t = 1.5 on the wall clock is row 2 (0.5 s)
    np.testing.assert_allclose(m_late.reference_point(1.5), rows[1, 1:3], atol=1e-15)


def test_table_rows_before_first_time(tmp_path):
    write(tmp_path, "late.csv", "time,x,y,angle\n1.0, 0.1, 0.2, 10\n2.0, 0.3, 0.2, 10\n")
    m = make({"type": "table", "file": "late.csv"}, base_dir=tmp_path)
    rot, trans = m.pose(0.5)
    np.testing.assert_allclose(trans, [0.1, 0.2], atol=1e-15)   # origin center: trans = d
    np.testing.assert_allclose(m.velocity_field(0.5)[0], 0.0, atol=0)
    np.testing.assert_allclose(m.velocity_field(1.5)[0], [0.2, 0.0], atol=1e-14)
    assert m.max_speed([0, 0], [1, 1]) == pytest.approx(0.2, rel=1e-12)


def test_table_3d_euler_convention_and_knots(tmp_path):
    write(tmp_path, "t3.csv", TABLE_3D)
    c = np.array([0.1, -0.2, 0.3])
    m = make({"type": "table", "file": "t3.csv", "center": c.tolist()}, dim=3, base_dir=tmp_path)
    for t, x, y, z, a, b, g in table_rows("\n" + TABLE_3D):
        R = rx(math.radians(a)) @ ry(math.radians(b)) @ rz(math.radians(g))
        rot, trans = m.pose(t)
        np.testing.assert_allclose(rot, R, atol=1e-14)
        np.testing.assert_allclose(trans, c - R @ c + [x, y, z], atol=1e-14)
        np.testing.assert_allclose(m.reference_point(t), c + [x, y, z], atol=1e-15)
    # at the end of a segment, the constant angular velocity lands exactly on the next row
    r_end = m.pose(1.0 - 1e-9)[0]
    np.testing.assert_allclose(r_end, m.pose(1.0)[0], atol=1e-7)
    # hold after the end with zero velocity
    lin, spin = m.velocity_field(1.0)
    np.testing.assert_array_equal(lin, 0.0)
    np.testing.assert_array_equal(spin, 0.0)
    # bound over the box: at least every sampled |v| (world points, all times)
    lo, hi = [-0.5, -0.5, -0.5], [0.5, 0.5, 0.5]
    bound = m.max_speed(lo, hi)
    rng = np.random.default_rng(2)
    seen = 0.0
    for t in np.linspace(-0.1, 1.1, 61):
        lin, spin = m.velocity_field(t)
        for x in rng.uniform(-0.5, 0.5, size=(40, 3)):
            seen = max(seen, np.linalg.norm(lin + spin @ x))
    assert seen <= bound * (1 + 1e-12)
    assert seen >= 0.5 * bound  # a bound, but not a loose one


def test_start_time_rest_then_move():
    m = make({"type": "translation", "velocity": [1.0, 0.0], "start_time": 0.5})
    for t in (0.0, 0.2, 0.5):
        rot, trans = m.pose(t)
        np.testing.assert_array_equal(rot, np.eye(2))
        np.testing.assert_array_equal(trans, 0.0)
    np.testing.assert_array_equal(m.velocity_field(0.3)[0], 0.0)
    np.testing.assert_allclose(m.pose(1.5)[1], [1.0, 0.0], atol=EXACT)
    np.testing.assert_allclose(m.velocity_field(0.6)[0], [1.0, 0.0], atol=EXACT)
    m = make({"type": "rotation", "center": [0.0, 0.0, 0.0], "angular_velocity": 1.0, "start_time": 2.0}, dim=3)
    np.testing.assert_array_equal(m.pose(1.9)[0], np.eye(3))
    np.testing.assert_array_equal(m.velocity_field(1.9)[1], 0.0)
    np.testing.assert_allclose(m.pose(2.0 + math.pi)[0], np.diag([-1.0, -1.0, 1.0]), atol=1e-15)
    assert m.velocity_field(2.1)[1][1, 0] == pytest.approx(1.0, abs=EXACT)
    m = make({"type": "oscillation", "amplitude": 0.1, "frequency": 1.0, "direction": [0, 1], "start_time": 1.0})
    np.testing.assert_array_equal(m.pose(0.9)[1], 0.0)
    np.testing.assert_allclose(m.pose(1.25)[1], [0.0, 0.1], atol=1e-15)


def test_reference_point_follows_translation_not_rotation(tmp_path):
    tr = make({"type": "translation", "velocity": [0.0, 2.0, 0.0], "center": [1.0, 1.0, 1.0]}, dim=3)
    np.testing.assert_allclose(tr.reference_point(0.25), [1.0, 1.5, 1.0], atol=EXACT)
    # the reference point is a material point of the wall: it moves with lin + spin @ p
    write(tmp_path, "t2.csv", TABLE_2D)
    tb = make({"type": "table", "file": "t2.csv", "center": [0.5, 0.2]}, base_dir=tmp_path)
    for t in (0.2, 0.8, 1.5):
        p = tb.reference_point(t)
        rot, trans = tb.pose(t)
        p0 = np.linalg.solve(rot, p - trans)
        np.testing.assert_allclose(p0, [0.5, 0.2], atol=1e-14)  # always the same wall point: the center
    ro = make({"type": "rotation", "center": [0.2, 0.4], "angular_velocity": 3.0})
    for t in (0.0, 0.5, 10.0):
        np.testing.assert_allclose(ro.reference_point(t), [0.2, 0.4], atol=0)


# --------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("cfg, dim, key, words", [
    ({"type": "spin"}, 2, "type", "'translation'"),
    ({"velocity": [1, 0]}, 2, "type", "missing"),
    ({"type": "translation"}, 2, "velocity", "missing"),
    ({"type": "translation", "velocity": [1, 0, 0]}, 2, "velocity", "2 numbers [m/s]"),
    ({"type": "translation", "velocity": [1, 0], "speed": 3}, 2, "speed", "known keys: type, velocity"),
    ({"type": "rotation", "angular_velocity": 1.0}, 2, "center", "missing"),
    ({"type": "rotation", "center": [0, 0], "angular_velocity": "x"}, 2, "angular_velocity",
     "expected a number [rad/s], got 'x'"),
    ({"type": "rotation", "center": [0, 0], "angular_velocity": True}, 2, "angular_velocity", "[rad/s]"),
    ({"type": "rotation", "center": [0, 0], "angular_velocity": 1, "axis": [1, 0, 0]}, 2, "axis", "[0, 0, 1]"),
    ({"type": "rotation", "center": [0, 0, 0], "angular_velocity": 1, "axis": [0, 0, 0]}, 3, "axis", "length > 0"),
    ({"type": "rotation", "center": [0, 0, 0], "angular_velocity": 1, "axis": [0, 1]}, 3, "axis", "3 numbers"),
    ({"type": "oscillation", "amplitude": 0.0, "frequency": 1, "direction": [1, 0]}, 2, "amplitude", "> 0 [m]"),
    ({"type": "oscillation", "amplitude": 0.1, "frequency": -1, "direction": [1, 0]}, 2, "frequency", "> 0 [Hz]"),
    ({"type": "oscillation", "amplitude": 0.1, "frequency": 1, "direction": [0, 0]}, 2, "direction", "length > 0"),
    ({"type": "oscillation", "amplitude": 0.1, "frequency": 1, "direction": [1, 0], "phase": float("nan")}, 2,
     "phase", "[deg]"),
    ({"type": "oscillation", "amplitude": 0.1, "frequency": 1}, 2, "direction", "missing"),
    ({"type": "oscillation", "amplitude": 0.1, "frequency": 1, "direction": [1, 0], "axis": [0, 0, 1]}, 2,
     "axis", "known keys: type, amplitude, frequency, direction, phase, center, start_time"),
    ({"type": "table"}, 2, "file", "missing"),
    ({"type": "table", "file": 3}, 2, "file", "CSV file path"),
    ({"type": "translation", "velocity": [1, 0], "start_time": -1.0}, 2, "start_time", ">= 0 [s]"),
])
def test_bad_config_names_the_key(cfg, dim, key, words):
    msg = error(cfg, dim)
    assert f"motion.{key}:" in msg, msg
    assert words in msg, msg


@pytest.mark.parametrize("text, line, words", [
    ("time,x,y,angle\n0,0,0,0\n0,1,0,0\n", 3, "strictly increasing"),
    ("time,x,y,angle\n0,0,0,0\n1,1,0,0\n0.5,1,0,0\n", 4, "strictly increasing"),
    ("# c\ntime,x,y,angle\n0,0,0,0\n1,1,0\n", 4, "expected 4 comma-separated numbers"),
    ("time,x,y,angle\n0,0,0,0\n1,1,zero,0\n", 3, "column 'y': expected a number, got 'zero'"),
    ("time,x,y,angle\n0,0,0,0\n1,1,nan,0\n", 3, "finite"),
    ("0,0,0,0\n1,1,0,0\n", 1, "header row"),
    ("time,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n", 1, "header row"),
    ("time,x,y,angle\n0,0,0,0\n", None, "at least 2 rows"),
    ("# only a comment\n", None, "header row"),
])
def test_bad_table_names_file_and_line(tmp_path, text, line, words):
    write(tmp_path, "bad.csv", text)
    msg = error({"type": "table", "file": "bad.csv"}, 2, tmp_path)
    assert "motion.file:" in msg and str(tmp_path / "bad.csv") in msg, msg
    if line is not None:
        assert f"line {line}:" in msg, msg
    assert words in msg, msg


def test_bad_table_3d_and_missing_file(tmp_path):
    msg = error({"type": "table", "file": "nope.csv"}, 3, tmp_path)
    assert "no such file" in msg and str(tmp_path / "nope.csv") in msg, msg
    write(tmp_path, "big.csv", "time,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n1,0,0,0,0,0,200\n")
    msg = error({"type": "table", "file": "big.csv"}, 3, tmp_path)
    assert "big.csv, line 3:" in msg and "180 deg" in msg, msg
    write(tmp_path, "two.csv", TABLE_2D)
    msg = error({"type": "table", "file": "two.csv"}, 3, tmp_path)  # 2D columns in a 3D case
    assert "two.csv, line 3:" in msg and "time, x, y, z, rx, ry, rz" in msg, msg


def test_keys_table_and_no_taichi():
    assert set(Motion.KEYS) == {"translation", "rotation", "oscillation", "table", "free"}
    for req, opt in Motion.KEYS.values():
        assert "type" in req and "start_time" in opt
    # importing the module loads no Taichi (checked in a fresh interpreter: other tests may load it)
    code = "import sys, taichi_sph.walls.motion; print('taichi' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "False", out.stderr


def test_keys_table_is_the_schemas():
    """Motion.KEYS is derived from schema.MOTION: every schema key is taken by some type, every type's
    keys are schema keys, and the type key's choices are the types."""
    from taichi_sph.schema import MOTION, MOTION_KEYS

    assert Motion.KEYS is MOTION_KEYS
    assert Motion.TYPES == MOTION.key("type").choices == tuple(Motion.KEYS)
    names = [k.name for k in MOTION.keys]
    taken = {key for req, opt in Motion.KEYS.values() for key in req + opt}
    assert taken == set(names)
    for kind, (req, opt) in Motion.KEYS.items():
        assert not set(req) & set(opt), kind
        assert list(req) == [n for n in names if n in req], kind  # schema order
    assert Motion.KEYS["rotation"][0] == ("type", "center", "angular_velocity")
    assert Motion.KEYS["oscillation"][1] == ("phase", "center", "start_time")
