"""Open-boundary patches on the host: their geometry, the buffer lattice behind each, the
inlet speed schedule, the checks of the case keys and the capacity estimate.

A patch is flat: a centre c, a unit normal n into the fluid domain, in-plane unit tangents
and an extent (a segment's half-length, a disc's radius, a rectangle's half sides, a
polygon's vertices in the tangent frame).  Its buffer is `layers` element layers behind it:
the in-plane lattice (spacing ~s0, M points, each standing for the area a_p = A / M) repeated
at depths (l + 1/2) d_n, l = 0 .. layers-1, with d_n = s0^D / a_p so that every buffer
element holds the volume s0^D of a fluid element.  An inlet then passes exactly rho0 U A
(:func:`speed`), whatever the patch's size in spacings; the buffer length is layers d_n.

Nothing here imports Taichi (``taichi-sph info`` uses it before Taichi starts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import CaseError, where
from ..seeding import density_from_pressure

FLUID = -1  # the zone of a fluid element (taichi_sph.openings.zones)
SHAPE_CODES = {"segment": 0, "disc": 1, "rectangle": 2, "polygon": 3}
INLET, OUTLET = 0, 1
PERPENDICULAR_TOLERANCE = 1e-6  # |cos| between the patch and its normal, relative
CAPACITY_MARGIN = 1.05  # on the estimated inflow and on the domain's volume bound


@dataclass
class Patch:
    """One inlet or outlet (SI).  kind: INLET or OUTLET; index: its number in its section;
    center (D,), normal (D,) unit, tangents (D-1, D) unit; half: the half extents along the
    tangents (segment: (a,), rectangle: (a/2, b/2); disc: (R, R)); radius: the disc's R (else
    0); polygon: its vertices (P, 2) in the tangent frame (else None); area [m^D-1]; layers;
    spacing: d_n [m] between the buffer's layers; lattice: (M, D) points on the patch;
    profile: (M,) the profile factor of each lattice point, scaled so that its area mean is 1;
    profile_scale: that scale s of f = s (1 - (r/a)^2) (0: a uniform profile)."""

    name: str
    kind: int
    index: int
    config: object
    shape: str
    center: np.ndarray
    normal: np.ndarray
    tangents: np.ndarray
    half: tuple
    radius: float
    polygon: np.ndarray | None
    area: float
    layers: int
    spacing: float
    lattice: np.ndarray
    profile: np.ndarray
    profile_scale: float = 0.0

    @property
    def buffer_length(self) -> float:
        """Depth of the buffer behind the patch [m]."""
        return self.layers * self.spacing

    @property
    def label(self) -> str:
        return where("inlets" if self.kind == INLET else "outlets", self.index, self.name, array=True)

    def buffer_points(self) -> tuple[np.ndarray, np.ndarray]:
        """(points (M layers, D) [m], profile factor (M layers,)) of the buffer, layer by layer."""
        depths = (np.arange(self.layers) + 0.5) * self.spacing
        pts = np.concatenate([self.lattice - d * self.normal for d in depths])
        return pts, np.tile(self.profile, self.layers)

    def in_buffer(self, x: np.ndarray) -> np.ndarray:
        """Points x (N, D) strictly inside the buffer's prism: over the patch and between it and
        the buffer's far side (a relative margin of 1e-6 of the depth on both)."""
        d = (np.asarray(x, float) - self.center) @ self.normal
        tol = 1e-6 * self.buffer_length
        return (d < -tol) & (d > -self.buffer_length + tol) & within(self, x)

    def lateral(self, x: np.ndarray) -> np.ndarray:
        """(N, D-1) coordinates of points x (N, D) along the tangents, from the centre [m]."""
        return (np.asarray(x, float) - self.center) @ self.tangents.T


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _frame(normal: np.ndarray, up=None) -> np.ndarray:
    """In-plane unit tangents (D-1, D): 2D the normal turned by +90 deg; 3D `up` (or any
    direction) made perpendicular to the normal, then n x t1."""
    if len(normal) == 2:
        return np.array([[-normal[1], normal[0]]])
    guess = np.asarray(up, float) if up is not None else (
        np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0.0, 0.0]))
    t1 = _unit(guess - guess.dot(normal) * normal)
    return np.array([t1, np.cross(normal, t1)])


def _inside_polygon(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Crossing-number test of points p (N, 2) against the polygon (P, 2)."""
    inside = np.zeros(len(p), bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        crosses = (a[1] > p[:, 1]) != (b[1] > p[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = a[0] + (p[:, 1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
        inside ^= crosses & (p[:, 0] < xc)
    return inside


def _polygon_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _grid(half_a: float, half_b: float, s0: float) -> np.ndarray:
    """Square lattice of spacing s0 (half-offset from the centre) covering [-a, a] x [-b, b]."""
    na, nb = int(math.ceil(half_a / s0)), int(math.ceil(half_b / s0))
    u = (np.arange(-na, na) + 0.5) * s0
    w = (np.arange(-nb, nb) + 0.5) * s0
    g = np.stack(np.meshgrid(u, w, indexing="ij"), axis=-1).reshape(-1, 2)
    return g


def build_patch(item, kind: int, index: int, dim: int, s0: float, radius: float) -> Patch:
    """The Patch of a validated [[inlets]] / [[outlets]] entry (raises ValueError with the key
    at fault as its first argument and the reason as its second)."""
    normal = _unit(item.normal)
    shape = item.shape
    polygon = None
    disc_r = 0.0
    if shape == "segment":
        p0, p1 = (np.asarray(p, float) for p in item.points)
        length = float(np.linalg.norm(p1 - p0))
        if length <= 0:
            raise ValueError("points", "two different end points")
        if abs(float(np.dot(p1 - p0, normal))) > PERPENDICULAR_TOLERANCE * length:
            raise ValueError("normal", "a normal perpendicular to the segment")
        center = 0.5 * (p0 + p1)
        tangents = _frame(normal)
        half = (0.5 * length,)
        area = length
        m = max(1, int(round(length / s0)))
        local = ((np.arange(m) + 0.5) * (length / m) - 0.5 * length)[:, None]
        r = np.abs(local[:, 0]) / half[0]
    elif shape == "disc":
        center = np.asarray(item.center, float)
        disc_r = float(item.radius)
        tangents = _frame(normal)
        half = (disc_r, disc_r)
        area = math.pi * disc_r ** 2
        g = _grid(disc_r, disc_r, s0)
        local = g[np.hypot(g[:, 0], g[:, 1]) < disc_r]
        if len(local) == 0:  # a disc smaller than a spacing: one line through its centre
            local = np.zeros((1, 2))
        r = np.hypot(local[:, 0], local[:, 1]) / disc_r
    elif shape == "rectangle":
        center = np.asarray(item.center, float)
        up = np.asarray(item.up, float)
        if np.linalg.norm(up - up.dot(normal) * normal) <= PERPENDICULAR_TOLERANCE * np.linalg.norm(up):
            raise ValueError("up", "a direction not along the normal")
        tangents = _frame(normal, up)
        a, b = item.size
        half = (0.5 * a, 0.5 * b)
        area = a * b
        na, nb = max(1, int(round(a / s0))), max(1, int(round(b / s0)))
        u = (np.arange(na) + 0.5) * (a / na) - 0.5 * a
        w = (np.arange(nb) + 0.5) * (b / nb) - 0.5 * b
        local = np.stack(np.meshgrid(u, w, indexing="ij"), axis=-1).reshape(-1, 2)
        r = np.zeros(len(local))
    else:  # polygon
        pts = np.asarray(item.points, float)
        if len(pts) < 3:
            raise ValueError("points", "at least 3 vertices")
        center = pts.mean(axis=0)
        scale = float(np.max(np.linalg.norm(pts - center, axis=1)))
        if scale <= 0 or np.max(np.abs((pts - center) @ normal)) > PERPENDICULAR_TOLERANCE * scale:
            raise ValueError("normal", "a normal perpendicular to the polygon's plane (its vertices coplanar)")
        edge = pts[1] - pts[0]
        tangents = _frame(normal, edge if np.linalg.norm(edge) > 0 else None)
        polygon = (pts - center) @ tangents.T
        area = _polygon_area(polygon)
        if area <= 0:
            raise ValueError("points", "vertices enclosing an area")
        ext = np.max(np.abs(polygon), axis=0)
        half = (float(ext[0]), float(ext[1]))
        g = _grid(ext[0], ext[1], s0)
        local = g[_inside_polygon(g, polygon)]
        if len(local) == 0:
            local = polygon.mean(axis=0)[None, :]
        r = np.zeros(len(local))
    lattice = center + local @ tangents
    a_p = area / len(lattice)
    spacing = s0 ** dim / a_p
    layers = item.layers if item.layers is not None else max(1, int(math.ceil(radius / spacing - 1e-9)))
    parabolic = getattr(item, "profile", "uniform") == "parabolic"
    scale = 0.0
    if parabolic:
        f = np.clip(1.0 - r ** 2, 0.0, None)
        scale = 1.0 / f.mean()  # the lattice's mean speed is U exactly
        f = scale * f
    else:
        f = np.ones(len(lattice))
    return Patch(name=item.name, kind=kind, index=index, config=item, shape=shape, center=center, normal=normal,
                 tangents=tangents, half=half, radius=disc_r, polygon=polygon, area=float(area), layers=int(layers),
                 spacing=float(spacing), lattice=lattice, profile=f, profile_scale=scale)


OUTLINE_SEGMENTS = 48  # of a disc's outline


def outline(p: Patch) -> tuple[np.ndarray, np.ndarray]:
    """(points (P, D) [m], segments (F, 2)): the patch's edge, for renderers."""
    if p.shape == "segment":
        t = p.tangents[0] * p.half[0]
        return np.array([p.center - t, p.center + t]), np.array([[0, 1]])
    if p.shape == "disc":
        a = np.linspace(0.0, 2 * np.pi, OUTLINE_SEGMENTS, endpoint=False)
        local = p.radius * np.stack([np.cos(a), np.sin(a)], axis=1)
    elif p.shape == "rectangle":
        local = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * np.asarray(p.half)
    else:
        local = p.polygon
    pts = p.center + local @ p.tangents
    k = np.arange(len(pts))
    return pts, np.stack([k, np.roll(k, -1)], axis=1)


def patches_of(cfg) -> list[Patch]:
    """The inlets, then the outlets, of a validated case."""
    s0 = cfg.method.element_size
    radius = cfg.method.kernel_distance_factor * s0
    dim = cfg.case.dimension
    return ([build_patch(it, INLET, i, dim, s0, radius) for i, it in enumerate(cfg.inlets)]
            + [build_patch(it, OUTLET, i, dim, s0, radius) for i, it in enumerate(cfg.outlets)])


def speed(inlet, area: float, t: float) -> float:
    """The mean inflow speed U [m/s] of an inlet entry at time t [s]: 0 outside its start and
    end times, else its velocity, flow_rate / area, or its table (linear, held at the ends)."""
    if t < inlet.start_time or (inlet.end_time is not None and t >= inlet.end_time):
        return 0.0
    if inlet.velocity is not None:
        return inlet.velocity
    if inlet.flow_rate is not None:
        return inlet.flow_rate / area
    ts, us = zip(*inlet.velocity_table)
    return float(np.interp(t, ts, us))


def inflow_volume(inlet, area: float, t_end: float) -> float:
    """Volume [m^D] an inlet brings in over [0, t_end] (integral of U A; U >= 0, the case check)."""
    t0 = inlet.start_time
    t1 = min(t_end, inlet.end_time if inlet.end_time is not None else math.inf)
    if t1 <= t0:
        return 0.0
    if inlet.velocity_table is None:
        return speed(inlet, area, t0) * area * (t1 - t0)
    ts = sorted({t0, t1, *(t for t, _ in inlet.velocity_table if t0 < t < t1)})
    vol = 0.0
    for a, b in zip(ts, ts[1:]):  # the table is linear between its rows: the trapezoid rule is exact
        vol += 0.5 * (speed(inlet, area, a) + speed(inlet, area, b * (1 - 1e-15))) * (b - a)
    return vol * area


def buffer_count(patches) -> int:
    return sum(len(p.lattice) * p.layers for p in patches)


def estimated_capacity(cfg, n_start: int, patches) -> int:
    """The default capacity (see the schema's [domain] capacity) for n_start elements at the
    start (buffers included): the start plus the inflow by the end time, with outlets at most
    the domain's volume over s0^D plus the inlets' buffers (which overlap nothing)."""
    s0 = cfg.method.element_size
    dim = cfg.case.dimension
    inflow = sum(inflow_volume(p.config, p.area, cfg.case.end_time) for p in patches if p.kind == INLET)
    est = n_start + int(math.ceil(CAPACITY_MARGIN * inflow / s0 ** dim))
    if cfg.outlets:
        volume = math.prod(b - a for a, b in zip(cfg.domain.min, cfg.domain.max))
        bound = int(math.ceil(CAPACITY_MARGIN * volume / s0 ** dim)) + buffer_count(
            [p for p in patches if p.kind == INLET])
        est = min(est, max(n_start, bound))
    return est


def placing_key(shape: str) -> str:
    """The key that places a patch of this shape: what a message about its position names."""
    return "points" if shape in ("segment", "polygon") else "center"


def check_open_boundaries(chk, v: dict, dim: int) -> None:
    """Cross-checks of [[inlets]] and [[outlets]] (config._cross_check's part): names, one speed
    key per inlet, shapes, buffers inside the domain, thermal keys."""
    inlets, outlets = v["inlets"], v["outlets"]
    if not inlets and not outlets:
        return
    method, dom = v["method"], v["domain"]
    s0 = method["element_size"]
    radius = method["kernel_distance_factor"] * s0
    thermal = v["thermal"]["enabled"]
    lo, hi = np.asarray(dom["min"], float), np.asarray(dom["max"], float)
    names: set = set()
    built: list = []  # the patches so far
    for section, items, kind in (("inlets", inlets, INLET), ("outlets", outlets, OUTLET)):
        for i, it in enumerate(items):
            def at(key, _i=i, _it=it, _s=section):
                return where(_s, _i, _it.name, key, array=True)
            if it.name in names or it.name == "time":
                chk.fail(at("name"), "a name not used by another inlet or outlet, nor 'time' (the columns of "
                         "boundaries.csv)", it.name)
            names.add(it.name)
            if np.linalg.norm(it.normal) == 0:
                chk.fail(at("normal"), "a non-zero vector pointing into the domain", list(it.normal))
            if kind == INLET:
                given = [k for k in ("velocity", "flow_rate", "velocity_table") if getattr(it, k) is not None]
                if len(given) != 1:
                    chk.fail(at("velocity"), "exactly one of velocity, flow_rate, velocity_table",
                             given or "none", show_got=True)
                if it.profile == "parabolic" and it.shape not in ("segment", "disc"):
                    chk.fail(at("profile"), "'uniform' for a rectangle or polygon (the parabolic profile is "
                             "defined across a segment or a disc)", it.profile)
                if it.density == "hydrostatic":
                    if it.free_surface is None:
                        chk.fail(at("free_surface"), "this key to be set with density = \"hydrostatic\" (the "
                                 "height of the free surface [m])", show_got=False)
                    if not any(v["fluid"]["gravity"]):
                        chk.fail(at("density"), "'imposed' or 'extrapolated' without gravity", it.density)
                elif it.free_surface is not None:
                    chk.fail(at("free_surface"), "no free_surface unless density = \"hydrostatic\"", it.free_surface)
                if thermal and it.temperature is None:
                    chk.fail(at("temperature"), "this key to be set with [thermal] enabled = true (the inflow's "
                             "temperature [K])", show_got=False)
                if not thermal and it.temperature is not None:
                    chk.fail(at("temperature"), "no temperature while [thermal] enabled is false", it.temperature)
                if it.velocity_table is not None and any(u < 0 for _, u in it.velocity_table):
                    chk.fail(at("velocity_table"), "speeds U >= 0 (an inlet does not suck; use an outlet)",
                             [list(r) for r in it.velocity_table])
                if it.end_time is not None and it.end_time <= it.start_time:
                    chk.fail(at("end_time"), f"a time after start_time ({it.start_time:g} s)", it.end_time)
            try:
                patch = build_patch(it, kind, i, dim, s0, radius)
            except ValueError as exc:
                key, expected = exc.args
                chk.fail(at(key), expected, show_got=False)
            # the lattice, and where new elements are seeded: a buffer length behind it
            ends = np.concatenate([patch.lattice, patch.lattice - patch.buffer_length * patch.normal])
            tol = 1e-9 * float(np.max(hi - lo))
            periodic = np.asarray(dom["periodic"], bool)
            outside = [(a, float(ends[:, a].min()), float(ends[:, a].max())) for a in range(dim)
                       if not periodic[a] and (ends[:, a].min() < lo[a] - tol or ends[:, a].max() > hi[a] + tol)]
            if outside:
                a, e0, e1 = outside[0]
                place = placing_key(it.shape)
                chk.fail(at("layers" if it.layers is not None else place),
                         f"the patch and its buffer ({patch.layers} layers, {patch.buffer_length:.4g} m deep behind it) "
                         f"inside the domain; along axis {'xyz'[a]} they span {e0:.6g} .. {e1:.6g} m, the domain "
                         f"{lo[a]:g} .. {hi[a]:g} m (enlarge [domain] min/max)", show_got=False)
            mine = patch.buffer_points()[0]
            for other in built:  # two buffers in one place would each drive the other's elements
                shared = int(np.count_nonzero(other.in_buffer(mine)) + np.count_nonzero(
                    patch.in_buffer(other.buffer_points()[0])))
                if shared:
                    place = placing_key(it.shape)
                    chk.fail(at(place), f"a buffer clear of the buffer of {other.label} (they overlap: {shared} "
                             f"buffer points of the two lie in the other's)", show_got=False)
            built.append(patch)


def with_buffers(cfg, patches, x0, v0, rho0, temp0, warnings):
    """The seeded fluid without the lattice points inside a buffer, then each patch's buffer
    elements (inlets: the velocity, density and temperature at t = 0; outlets: only behind
    the fluid in front of them, within a spacing, with its mean velocity, the outlet's density
    or rho0, the fluid's initial temperature), and the zone of each."""
    fl = cfg.fluid
    keep = np.ones(len(x0), bool)
    for p in patches:
        d = (x0 - p.center) @ p.normal
        inside = (d < 0) & (d > -p.buffer_length) & within(p, x0)
        if inside.any():
            warnings.append(f"{cfg.source}: {p.label}: {int(inside.sum())} fluid lattice points in its buffer were "
                            f"left out (the buffer holds its own elements)")
        keep &= ~inside
    xs, vs, rs, ts, zs = [x0[keep]], [v0[keep]], [rho0[keep]], [temp0[keep]], [np.full(int(keep.sum()), FLUID)]
    g = np.asarray(fl.gravity, float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.zeros_like(g)
    for k, p in enumerate(patches):
        pts, f = p.buffer_points()
        c = p.config
        rho = np.full(len(pts), fl.density)
        if p.kind == INLET:
            u = speed(c, p.area, 0.0)
            vel = (u * f)[:, None] * p.normal
            if c.density == "hydrostatic":
                pres = fl.density * np.linalg.norm(g) * (c.free_surface - pts @ up)
                rho = density_from_pressure(pres, fl.density, fl.sound_speed, fl.equation_of_state, fl.tait_exponent)
            temp = c.temperature if c.temperature is not None else np.nan
        else:  # moving on as the fluid in front of it starts (frozen: it keeps that velocity)
            d = (xs[0] - p.center) @ p.normal
            front = (d >= 0) & (d < p.buffer_length) & within(p, xs[0])
            lines = _occupied_lines(p, xs[0][front], cfg.method.element_size)
            filled = np.array([tuple(cell) in lines for cell in _line_cells(p, pts, cfg.method.element_size)], bool)
            pts = pts[filled]  # an outlet's buffer starts filled only behind the fluid in front of it
            rho = rho[filled]
            vel = np.tile(vs[0][front].mean(axis=0) if front.any() else np.zeros(len(p.normal)), (len(pts), 1))
            if c.pressure is not None:
                rho = density_from_pressure(np.full(len(pts), c.pressure), fl.density, fl.sound_speed,
                                            fl.equation_of_state, fl.tait_exponent)
            temp = fl.initial_temperature if fl.initial_temperature is not None else np.nan
        xs.append(pts)
        vs.append(vel)
        rs.append(rho)
        ts.append(np.full(len(pts), temp))
        zs.append(np.full(len(pts), k if p.kind == INLET else k + len(patches)))  # (openings.zones: the start's)
    return (np.concatenate(xs), np.concatenate(vs), np.concatenate(rs), np.concatenate(ts),
            np.concatenate(zs).astype(np.int32))


def _line_cells(p, x, s0) -> np.ndarray:
    """(N, D-1) integer cells of s0 of points x along the patch's tangents."""
    return np.floor(p.lateral(x) / s0).astype(int)


def _occupied_lines(p, x, s0) -> set:
    """The tangential cells (and their neighbours) that hold one of the points x."""
    cells = set()
    for c in _line_cells(p, x, s0):
        for off in np.ndindex(*(3,) * len(c)):
            cells.add(tuple(int(a) + int(o) - 1 for a, o in zip(c, off)))
    return cells


def within(p, x) -> np.ndarray:
    """Points x over patch p (their projection along its normal inside it)."""
    lat = p.lateral(x)
    if p.shape == "segment":
        return np.abs(lat[:, 0]) <= p.half[0]
    if p.shape == "disc":
        return np.hypot(lat[:, 0], lat[:, 1]) <= p.radius
    if p.shape == "rectangle":
        return (np.abs(lat[:, 0]) <= p.half[0]) & (np.abs(lat[:, 1]) <= p.half[1])
    return _inside_polygon(lat, p.polygon)


def check_clear_of_walls(cfg, patches, walls) -> None:
    """CaseError for a patch with lattice points on a wall's solid side (built walls, which
    answer ``fluid_distance``): its elements would be seeded in the wall, which does not
    push buffer elements. An open surface has no solid side; a patch may end on a wall."""
    for p in patches:
        for w in walls:
            inside = int(np.count_nonzero(w.fluid_distance(p.lattice) < 0.0))
            if inside:
                place = placing_key(p.shape)
                raise CaseError(f"{cfg.source}: {p.label} {place}: expected a patch on the fluid side of the walls; "
                                f"{inside} of its {len(p.lattice)} lattice points are inside wall '{w.config.name}'")


def state_capacity(cfg, patches, n_start: int) -> int:
    """Elements the state holds: [domain] capacity, or the estimate; CaseError when the
    given capacity cannot hold the start, or the inflow of a case without outlets."""
    if not patches:
        return n_start
    estimate = estimated_capacity(cfg, n_start, patches)
    given = cfg.domain.capacity
    if given is None:
        return max(estimate, n_start)
    at = f"{cfg.source}: [domain] capacity"
    if given < n_start:
        raise CaseError(f"{at}: expected at least the {n_start} elements of the start (fluid and buffers), got {given}")
    if not cfg.outlets and given < estimate:
        raise CaseError(f"{at}: expected at least {estimate} elements: the inlets bring about "
                        f"{estimate - n_start} by the end time {cfg.case.end_time:g} s and nothing leaves (there "
                        f"are no outlets), got {given}")
    return int(given)
