"""The case-file schema: every key with its type, unit, default and meaning.

This table is the single source of truth: :mod:`taichi_sph.config` validates against it
and ``taichi-sph schema`` prints it as the Markdown reference in the README.
"""

from __future__ import annotations

from dataclasses import dataclass

from .walls.law_registry import THERMAL_WALLS, WALL_LAWS

REQUIRED = object()  # sentinel: the key has no default


@dataclass(frozen=True)
class Key:
    name: str
    kind: str  # see config._check_value for the kinds
    default: object = REQUIRED
    unit: str = "-"
    doc: str = ""
    choices: tuple = ()
    shapes: tuple = ()  # walls only: the shapes this key applies to (empty: all)
    types: tuple = ()  # walls.motion only: the motion types that take this key (empty: all); required by
    #                    each of them when the default is REQUIRED
    required_by: tuple = ()  # walls.motion only: types that require this key although it has a default


@dataclass(frozen=True)
class Section:
    name: str
    doc: str
    keys: tuple
    array: bool = False  # [[name]] array of tables
    required: bool = True

    def key(self, name: str) -> Key | None:
        for k in self.keys:
            if k.name == name:
                return k
        return None


KERNELS = ("wendland", "cubic", "quintic")
INTEGRATORS = ("midpoint", "verlet")  # method.time_integrator (taichi_sph.integrator)
EOS = ("tait", "linear")
BOUNDARY_TYPES = tuple(WALL_LAWS)  # the wall-law registry names the choices
THERMAL_BOUNDARY_TYPES = tuple(THERMAL_WALLS)
WALL_SHAPES = ("box", "plane", "sphere", "cylinder", "mesh", "polygon", "polyline")
FLUID_SIDES = ("inside", "outside", "both")
PROBE_QUANTITIES = ("pressure", "velocity", "density", "temperature")
PATCH_SHAPES = ("segment", "disc", "rectangle", "polygon")  # open boundaries (taichi_sph.openings)
INLET_PROFILES = ("uniform", "parabolic")
INLET_DENSITIES = ("imposed", "hydrostatic", "extrapolated")
OUTLET_VELOCITIES = ("frozen", "extrapolated")


def _patch_keys(what: str) -> tuple:
    """The geometry keys an inlet and an outlet share."""
    return (
        Key("name", "name", doc=f"{what} name; its columns in `boundaries.csv` (not the name of another inlet or "
                                "outlet)."),
        Key("shape", "choice", unit="-", doc="The flat patch: `segment` (2D), `disc`, `rectangle` or `polygon` (3D).",
            choices=PATCH_SHAPES),
        Key("points", "points", unit="m", doc="segment: its two ends [[x0, y0], [x1, y1]]; polygon: its vertices "
                                              "[[x, y, z], ...] (coplanar, in order, at least 3).",
            shapes=("segment", "polygon")),
        Key("center", "vec", unit="m", doc="Centre of the disc or rectangle.", shapes=("disc", "rectangle")),
        Key("radius", "pos_float", unit="m", doc="Radius of the disc.", shapes=("disc",)),
        Key("size", "pair", unit="m", doc="Side lengths [a, b] of the rectangle.", shapes=("rectangle",)),
        Key("up", "vec3", unit="-", doc="In-plane direction of the rectangle's side a (any length > 0, not along "
                                        "`normal`).", shapes=("rectangle",)),
        Key("normal", "vec", unit="-", doc="Normal of the patch pointing into the fluid domain (any length > 0; "
                                           "perpendicular to the patch)."),
        Key("layers", "pos_int", None, "-",
            "Element layers of the buffer behind the patch; default ceil(R / d_n), R the kernel radius and d_n ~ s0 "
            "the layers' spacing (docs/open_boundaries.md (O-1)), so that an element just inside the domain has "
            "full support. The buffer, with room for the elements seeded at its far side, must lie inside the "
            "domain."),
    )

SECTIONS = (
    Section("case", "What is run and for how long.", (
        Key("name", "name", doc="Case name; the default output directory is `runs/<name>`."),
        Key("dimension", "int", unit="-", doc="2 or 3.", choices=(2, 3)),
        Key("end_time", "pos_float", unit="s", doc="Simulated time at which the run stops."),
        Key("output_interval", "pos_float", unit="s", doc="Interval between particle frames (`frames/*.vtp`)."),
        Key("history_interval", "pos_float", None, "s",
            "Interval between rows of `probes.csv` and `walls.csv`; default `output_interval`."),
    )),
    Section("domain", "The box that holds the particles; an element leaving it is removed and counted.", (
        Key("min", "vec", unit="m", doc="Lower corner."),
        Key("max", "vec", unit="m", doc="Upper corner."),
        Key("periodic", "vec_bool", None, "-",
            "Per axis, whether the domain wraps around (channel flows); default all false."),
        Key("capacity", "pos_int", None, "elements",
            "Most elements the case can hold at once (fluid and open-boundary buffers). Default: the elements at "
            "the start, without inlets; with inlets, the start plus what the inlets bring by `end_time` (5 % "
            "margin), at most the domain's volume over s0^D (plus the inlets' buffers) when there are outlets. "
            "`taichi-sph info` prints it and its memory; a run that fills it stops cleanly, files kept."),
    )),
    Section("fluid", "One Newtonian fluid.", (
        Key("density", "pos_float", unit="kg/m3", doc="Reference density rho0."),
        Key("viscosity", "nonneg_float", unit="Pa s", doc="Dynamic viscosity mu (Morris et al. 1997 laminar term)."),
        Key("sound_speed", "pos_float", unit="m/s",
            doc="Artificial sound speed c; about 10x the largest expected velocity keeps Mach < 0.1."),
        Key("gravity", "vec", unit="m/s2", doc="Body force per unit mass, e.g. [0, -9.81]."),
        Key("equation_of_state", "choice", "tait", "-",
            "`tait`: p = rho0 c^2/gamma ((rho/rho0)^gamma - 1); `linear`: p = c^2 (rho - rho0).", EOS),
        Key("tait_exponent", "pos_float", 7.0, "-", "gamma of the Tait equation."),
        Key("specific_heat", "pos_float", None, "J/(kg K)", "Specific heat c_p; required when `[thermal] enabled`."),
        Key("thermal_conductivity", "pos_float", None, "W/(m K)",
            "Thermal conductivity k (Cleary & Monaghan 1999 conduction between elements, and walls); required "
            "when `[thermal] enabled`."),
        Key("initial_temperature", "pos_float", None, "K",
            "Temperature of the fluid at the start (a block may set its own); required when `[thermal] enabled`."),
    )),
    Section("thermal", "Heat transfer: a temperature per element, conduction between elements (Cleary & Monaghan "
                       "1999), `m c_p dT/dt = sum Q`, and heat from walls with `thermal_boundary_type = "
                       "\"fixed_temperature\"` (docs/walls.md 2-55..2-57). The time step obeys 0.1 rho c_p h^2 / k.", (
        Key("enabled", "bool", False, "-", "Switch the thermal model on."),
    ), required=False),
    Section("method", "Discretisation and time stepping.", (
        Key("element_size", "pos_float", unit="m", doc="Initial element spacing s0; element mass rho0 s0^D."),
        Key("kernel", "choice", "wendland", "-", "Smoothing kernel.", KERNELS),
        Key("kernel_distance_factor", "pos_float", 2.6, "-",
            "Kernel support radius R = factor * s0; h = R/2 (wendland, cubic) or R/3 (quintic)."),
        Key("time_step_factor", "pos_float", 0.25, "-", "C_t in dt = C_t h / (c + max|v|)."),
        Key("time_integrator", "choice", "midpoint", "-",
            "`midpoint`: kick-drift-kick with the density at the drift's midpoint, two neighbour loops per step "
            "(docs/fluid.md (F-22)); `verlet`: the two-step Verlet scheme of DualSPHysics, one neighbour loop per "
            "step and an Euler step every `verlet_euler_interval` steps (docs/fluid.md (F-22b)).", INTEGRATORS),
        Key("verlet_euler_interval", "pos_int", 40, "-",
            "With `time_integrator = \"verlet\"`: every how many steps an Euler step (Crespo et al. 2015: 40)."),
        Key("fixed_time_step", "pos_float", None, "s", "Fixed time step; overrides the adaptive step when set."),
        Key("delta_sph", "nonneg_float", 0.1, "-",
            "Density diffusion coefficient delta (Molteni & Colagrossi 2009 with the hydrostatic correction "
            "of Fourtakas et al. 2019); 0 switches it off."),
        Key("artificial_viscosity", "nonneg_float", 0.0, "-",
            "Monaghan (1992) artificial viscosity alpha; 0.01-0.1 for violent free-surface flows."),
        Key("wall_pressure_correction", "bool", False, "-",
            "Complete the pressure force of elements within a kernel radius of a wall with the neighbours the "
            "wall cuts off: beyond the spring range h_n their push 2 max(p_i, 0) (m/rho_i) P, P the cut-off "
            "kernel field ray-cast from the wall's distance field (corners, edges, curved and concave walls; "
            "reaction on the wall; docs/walls.md (C-1)..(C-3)). Removes most of the near-wall pressure excess of "
            "the plain model; not in the source model, so off by default."),
        Key("wall_moment_correction", "bool", False, "-",
            "With wall_pressure_correction: also renormalise the pressure gradient along each wall by "
            "(I - B)^-1, B the cut-off part of its first moment (docs/walls.md (C-4); reaction on the wall). "
            "Removes most of the near-edge pressure error of a 3D tank; in 2D it leaves the floor layers ~2 % of "
            "rho g H high and a floating box 3 % deep, so off by default."),
        Key("wall_diffusion_correction", "bool", True, "-",
            "Give elements between h_t and a kernel radius from a wall the viscous force and the heat conduction "
            "of the neighbours the wall cuts off, as mirror elements carrying the wall's values extrapolated "
            "linearly: a = -2 nu W_plane(d) v_t / d on `no_slip_laminar` walls, dT/dt = 2 alpha W_plane(d) "
            "(T_w - T_i) / d on `fixed_temperature` walls that are not turbulent (reaction on the wall). Inside h_t "
            "eqs. (2-51)/(2-55) act alone. Not in the source model, whose near-wall layers then run ~5 % fast in "
            "a Poiseuille flow; false gives the source model."),
        Key("particle_shifting", "nonneg_float", 0.0, "-",
            "A of the particle shifting dr = -A h |v| dt grad C after each step (Lind et al. 2012, Skillen et al. "
            "2013), C the element concentration completed at walls by the wall pressure correction's cut-off field "
            "(which it needs), faded out at the free surface; lets the element file at a wall spread into the gap "
            "beside it (docs/wall_layer.md). 0: off (the source model)."),
    )),
    Section("output", "What the run writes besides `summary.json`.", (
        Key("frames", "bool", True, "-", "Write particle frames `frames/frame_NNNNNN.vtp` and `particles.pvd`."),
        Key("wall_loads", "bool", False, "-",
            "With every frame, write each wall's surface (its mesh, or a tessellation of the primitive) as "
            "`walls/<wall>_NNNNNN.vtp` with the loads of that step per face: `pressure` [Pa], `shear` [Pa], "
            "`force` [N] (2D: per m depth), `contacts`; and `walls.pvd`."),
        Key("checkpoint_interval", "pos_float", None, "s",
            "Simulated time between checkpoints `checkpoints/checkpoint_NNNNNNNNNN.npz` (the complete state; "
            "`taichi-sph run --resume DIR` continues from the newest), written after the first step at or past "
            "each multiple and at the end time; default none: only SIGTERM and SIGINT (Ctrl-C) write one, "
            "before the run stops."),
        Key("checkpoint_keep", "pos_int", 2, "-", "How many checkpoints to keep (the oldest are removed)."),
    ), required=False),
    Section("fluid_blocks", "Regions filled with fluid at the start, on a lattice of spacing s0 "
                            "(first layer s0/2 inside the block; lattice points closer than s0/2 to a wall are dropped).", (
        Key("min", "vec", None, "m", "Lower corner of the block; required unless `inside_wall` is set."),
        Key("max", "vec", None, "m", "Upper corner of the block; required unless `inside_wall` is set."),
        Key("inside_wall", "name", None, "-",
            "Fill the inside of this closed wall (a container: `fluid_side = \"inside\"`) instead of a box; with "
            "`min`/`max` also set, only the part of the inside within the box."),
        Key("initial_velocity", "vec", None, "m/s", "Initial velocity; default zero."),
        Key("temperature", "pos_float", None, "K", "Initial temperature of this block; default "
                                                     "`[fluid] initial_temperature` (thermal model only)."),
        Key("hydrostatic", "bool", True, "-",
            "Start with the hydrostatic density of a column whose free surface is the block's top "
            "(along gravity), so that a resting fluid starts near equilibrium."),
    ), array=True),
    Section("walls", "Walls, each a surface voxelised into a distance grid and touched the way a DEM code touches "
                     "it: the spring-dashpot normal force of docs/walls.md (2-49)/(2-50), a tangential law (2-51..2-54) "
                     "and wall heat (2-55..2-57). Closed shapes get a signed field; open ones (plane with `both`, "
                     "polyline, open meshes) an unsigned one, with fluid on both sides.", (
        Key("name", "name", doc="Wall name; used for columns in `walls.csv`."),
        Key("shape", "choice", unit="-", doc="Geometry kind (`polygon`, `polyline`: 2D only; `cylinder`: 3D only; "
                                             "`sphere` is a circle in 2D).", choices=WALL_SHAPES),
        Key("min", "vec", unit="m", doc="Lower corner.", shapes=("box",)),
        Key("max", "vec", unit="m", doc="Upper corner.", shapes=("box",)),
        Key("point", "vec", unit="m", doc="A point on the plane.", shapes=("plane",)),
        Key("normal", "vec", unit="-", doc="Plane normal, pointing to the fluid (any length > 0).", shapes=("plane",)),
        Key("center", "vec", unit="m", doc="Centre (cylinder: the midpoint of its axis).", shapes=("sphere", "cylinder")),
        Key("radius", "pos_float", unit="m", doc="Radius.", shapes=("sphere", "cylinder")),
        Key("axis", "vec3", unit="-", doc="Axis direction (any length > 0).", shapes=("cylinder",)),
        Key("length", "pos_float", unit="m", doc="Length along the axis, flat caps included.", shapes=("cylinder",)),
        Key("points", "points", unit="m",
            doc="2D only: vertices [[x, y], ...]; a polygon is closed automatically, a polyline is open.",
            shapes=("polygon", "polyline")),
        Key("file", "path", unit="-",
            doc="Triangle mesh (STL, OBJ or PLY), relative to the case file. In 2D the mesh is cut by the plane "
                "z = 0 (after the transform) and its section is the wall.", shapes=("mesh",)),
        Key("scale", "pos_float", 1.0, "-", "Factor applied to the mesh coordinates (e.g. 0.001 for a file in mm), "
                                             "about the origin, first.", shapes=("mesh",)),
        Key("rotate", "vec3", None, "deg",
            "Rotation applied after `scale`, about the origin: intrinsic x-y-z Euler angles [a, b, c], "
            "R = Rx(a) Ry(b) Rz(c); default none.", shapes=("mesh",)),
        Key("translate", "vec3", None, "m", "Translation applied last; default none.", shapes=("mesh",)),
        Key("fluid_side", "choice", None, "-",
            "Side(s) the fluid is on. box: default `inside` (a tank); plane: `outside` = the normal side "
            "(default) or `both`; sphere, cylinder: default `outside` (an obstacle), or `inside`; polygon: "
            "required, `inside` or `outside`; polyline: `both` only; mesh: default `outside` for a watertight "
            "mesh and `both` for an open one; `inside`/`outside` on a mesh that is not watertight is repaired "
            "(with a warning) or refused. On a closed side an element that got through is pushed back.",
            FLUID_SIDES),
        Key("boundary_type", "choice", "free_slip", "-",
            "Tangential law while d < f_t s0, on v_t relative to the wall: `free_slip` (none); `no_slip_laminar` "
            "(2-51), F_t = -mu A v_t / d_eff; `no_slip_turbulent` (2-52..2-54), F_t = -rho u_tau^2 A v_t/|v_t| with "
            "u_tau from the law of the wall (laminar below `viscous_sublayer_y_plus`). A = s0^(D-1), "
            "d_eff = max(d, `distance_floor_factor` s0).", BOUNDARY_TYPES),
        Key("roughness", "nonneg_float", 0.0, "m",
            "Equivalent sand-grain roughness k_s of a `no_slip_turbulent` wall: the log law is shifted by the "
            "Cebeci-Bradshaw Delta B(k_s+), k_s+ = rho u_tau k_s / mu (smooth below k_s+ = 2.25, fully rough above "
            "90); 0: smooth."),
        Key("kappa", "pos_float", 0.4187, "-", "von Karman constant of the log law (Launder & Spalding 1974)."),
        Key("log_law_e", "pos_float", 9.793, "-", "E of the log law u+ = ln(E y+) / kappa."),
        Key("viscous_sublayer_y_plus", "pos_float", 11.225, "-",
            "y+_v: below it u+ = y+ (laminar); where the two branches meet for the default kappa and E."),
        Key("distance_floor_factor", "pos_float", 0.25, "-",
            "d_eff = max(d, factor s0) in the tangential force and the wall heat, so that an element pushed into "
            "the wall cannot make them singular."),
        Key("thermal_boundary_type", "choice", "adiabatic", "-",
            "`adiabatic` (no heat) or `fixed_temperature` (heat to elements with d < f_t s0: conduction "
            "Q = k A (T_w - T_i)/d_eff, or the turbulent wall function (2-55) on a `no_slip_turbulent` wall).",
            THERMAL_BOUNDARY_TYPES),
        Key("temperature", "pos_float", None, "K", "Wall temperature T_w; required with `fixed_temperature`."),
        Key("wall_prandtl_number", "pos_float", 0.85, "-",
            "Turbulent (wall) Prandtl number Pr_w of the thermal wall function (2-56)/(2-57)."),
        Key("stiffness_factor", "pos_float", 0.5, "-", "f_k in K = f_k rho c^2 s0^(D-2), eq. (2-50)."),
        Key("damping_factor", "nonneg_float", 0.0, "-",
            "f_d: damping as a fraction of critical, C = f_d 2 sqrt(m K), eq. (2-49)."),
        Key("normal_distance_factor", "pos_float", 0.5, "-", "f_n: the normal force acts while d < f_n s0."),
        Key("tangential_distance_factor", "pos_float", 1.0, "-",
            "f_t: the tangential force and the wall heat act while d < f_t s0."),
        Key("voxel_size", "pos_float", None, "m", "Voxel size of the wall's distance grid; default s0/2."),
        Key("cut_interactions", "bool", False, "-",
            "Drop element-element interactions across this wall (pairs on opposite sides of it, each behind the "
            "other's tangent plane of the wall), so that a thin wall separates the fluid on its two sides. Off by "
            "default: as in the source model, elements interact through a wall."),
        Key("motion", "motion", None, "-", "Prescribed rigid motion, a `[walls.motion]` table (below); "
                                            "default: the wall stands still. A `plane` may only slide along "
                                            "itself (a moving plate in a Couette flow)."),
    ), array=True, required=False),
    Section("probes", "Points where the fluid is sampled (Shepard-normalised SPH interpolation) "
                      "every `history_interval` into `probes.csv`.", (
        Key("name", "name", doc="Probe name; column prefix in `probes.csv`."),
        Key("position", "vec", unit="m", doc="Probe position."),
        Key("quantity", "choice", unit="-", doc="`pressure` [Pa], `velocity` [m/s] (one column per axis), "
                                                "`density` [kg/m3], `temperature` [K] (thermal model only).",
            choices=PROBE_QUANTITIES),
    ), array=True, required=False),
    Section("wall_probes", "Pressure gauges on a wall: the fluid's mean normal push on a flat patch of the wall "
                           "(the load maps' face `pressure` averaged over the patch), every `history_interval` "
                           "into `probes.csv` [Pa]; a dry gauge reads 0 (docs/walls.md, wall probes).", (
        Key("name", "name", doc="Gauge name; its column in `probes.csv` (not the name of another probe)."),
        Key("wall", "name", doc="The wall the gauge is on."),
        Key("position", "vec", unit="m",
            doc="Centre of the gauge, on the wall's surface (within s0/2 of it) as the wall is written in the case; "
                "it moves with the wall."),
        Key("radius", "pos_float", None, "m",
            "The patch: the wall's surface within this distance of `position` whose normal is within 60 deg of "
            "the surface's there (a gauge by an edge does not take the face round the corner); default the "
            "kernel radius. A radius below ~s0 holds too few contacts to read a pressure."),
    ), array=True, required=False),
    Section("inlets", "Open boundaries where fluid enters (buffer-zone inlets, docs/open_boundaries.md): buffer "
                      "elements behind the patch move with the imposed velocity and density, take part in the "
                      "neighbour sums of the fluid, and become fluid when they cross the patch; a new buffer element "
                      "is seeded a buffer length upstream. Flows in `boundaries.csv`.", _patch_keys("Inlet") + (
        Key("velocity", "nonneg_float", None, "m/s", "Mean speed U along `normal` (0: closed). Give one of "
                                                     "`velocity`, `flow_rate`, `velocity_table`."),
        Key("flow_rate", "nonneg_float", None, "m3/s",
            "Volume flow Q (2D: m2/s, per m depth); U = Q / A, A the patch area (2D: length)."),
        Key("velocity_table", "table2", None, "s, m/s",
            "[[t, U], ...] with increasing t and U >= 0: U linear in between, held before the first and after the "
            "last row."),
        Key("profile", "choice", "uniform", "-",
            "`uniform`: U everywhere; `parabolic`: 1.5 U (1 - (r/a)^2) across a segment of half-length a, 2 U (1 - "
            "(r/a)^2) across a disc of radius a (the mean stays U).", INLET_PROFILES),
        Key("density", "choice", "imposed", "-",
            "`imposed`: rho0; `hydrostatic`: rho0 + rho0 |g| (free_surface - z) / c^2, z the height along -gravity; "
            "`extrapolated`: each buffer element takes the density of the fluid at its mirror point across the patch "
            "(Shepard interpolation; rho0 while no fluid is there).", INLET_DENSITIES),
        Key("free_surface", "float", None, "m", "With `density = \"hydrostatic\"`: the height (along -gravity) of "
                                                "the free surface above the inlet."),
        Key("temperature", "pos_float", None, "K", "Temperature of the inflow; required with [thermal] enabled."),
        Key("start_time", "nonneg_float", 0.0, "s", "The inlet flows from this time; before it its buffer stands still "
                                                    "(a closed nozzle)."),
        Key("end_time", "pos_float", None, "s", "The inlet stops at this time (its buffer stands still after); "
                                                "default never."),
    ), array=True, required=False),
    Section("outlets", "Open boundaries where fluid leaves: a fluid element crossing the patch outwards becomes a "
                       "buffer element of the outlet and is removed when it leaves the buffer's far side; counted in "
                       "`boundaries.csv`. A periodic axis remains the other way to let fluid through.",
            _patch_keys("Outlet") + (
        Key("pressure", "float", None, "Pa", "Pressure imposed on the buffer (its density from the equation of "
                                             "state); default: the density is extrapolated from the fluid at each "
                                             "buffer element's mirror point across the patch."),
        Key("velocity", "choice", "frozen", "-",
            "`frozen`: a buffer element keeps the velocity it crossed with (zero gradient); `extrapolated`: it takes "
            "the velocity of the fluid at its mirror point across the patch.", OUTLET_VELOCITIES),
    ), array=True, required=False),
)

MOTION_TYPES = ("translation", "rotation", "oscillation", "table", "free")
PRESCRIBED = ("translation", "rotation", "oscillation", "table")

# the [walls.motion] sub-table: its keys, and (`types`, `required_by`) which motion type takes and
# requires which; taichi_sph.walls.motion validates it against MOTION_KEYS, derived below
MOTION = Section("walls.motion", "Rigid motion of a wall (optional): prescribed (`translation`, `rotation`, "
                                 "`oscillation`, `table`) or `free` (a rigid body moved by the fluid, gravity, "
                                 "its contacts with the other walls and an optional spring; docs/bodies.md). The "
                                 "distance field stays in the wall's own frame; the wall's velocity at the contact "
                                 "point enters v_rel of (2-49) and (2-51..2-54). Loads and torques stay in "
                                 "`walls.csv`; the torque is about `center` (carried with the wall's translation), "
                                 "or the origin without one; a free body's about its centre of mass. A plane may "
                                 "only slide along itself: its geometry and torque reference stay, its surface "
                                 "velocity acts.", (
    Key("type", "choice", unit="-", doc="`translation`, `rotation`, `oscillation` (sinusoidal translation), "
                                        "`table` (piecewise linear poses from a file) or `free` (a rigid body).",
        choices=MOTION_TYPES),
    Key("velocity", "vec", None, "m/s", "translation: constant velocity (required); free: initial velocity of the "
                                        "centre of mass (default 0).", types=("translation", "free"),
        required_by=("translation",)),
    Key("center", "vec", None, "m", "rotation: required, the point the axis passes through; other prescribed types: "
                                    "the torque reference and (table) the point the angles turn about; default "
                                    "origin.", types=PRESCRIBED, required_by=("rotation",)),
    Key("axis", "vec3", None, "-", "rotation: axis direction, right-handed (3D; in 2D [0, 0, 1], the default).",
        types=("rotation",)),
    Key("angular_velocity", "angular", None, "rad/s",
        "rotation: angular velocity about `axis` (2D: counter-clockwise positive), required; free: initial "
        "angular velocity, 2D a number (counter-clockwise), 3D a list of 3 (world axes) (default 0).",
        types=("rotation", "free"), required_by=("rotation",)),
    Key("amplitude", "pos_float", unit="m", doc="oscillation: displacement amplitude A.", types=("oscillation",)),
    Key("frequency", "pos_float", unit="Hz", doc="oscillation: frequency f; x(t) = A sin(2 pi f t + phase) direction.",
        types=("oscillation",)),
    Key("direction", "vec", unit="-", doc="oscillation: direction of the displacement (any length > 0).",
        types=("oscillation",)),
    Key("phase", "float", 0.0, "deg", "oscillation: phase.", types=("oscillation",)),
    Key("file", "path", unit="-", doc="table: CSV relative to the case file; `#` comments, a header row, then "
                                      "2D `time, x, y, angle` or 3D `time, x, y, z, rx, ry, rz` [s, m, deg] "
                                      "(displacement, and rotation about `center`, 3D as intrinsic x-y-z Euler "
                                      "angles); linear between rows, held before the first and after the last.",
        types=("table",)),
    Key("density", "pos_float", None, "kg/m3", "free: the body's density rho_b; its mass is rho_b times the "
                                                "volume (2D: area, per m depth) of the closed wall. Give "
                                                "`density` or `mass`.", types=("free",)),
    Key("mass", "pos_float", None, "kg", "free: the body's mass (2D: kg per m depth), instead of `density`; the "
                                         "inertia from the geometry is scaled to it.", types=("free",)),
    Key("center_of_mass", "vec", None, "m", "free: centre of mass in the geometry as written; default the "
                                            "centroid. The geometric inertia is moved to it (parallel axes).",
        types=("free",)),
    Key("inertia", "inertia", None, "kg m2", "free: inertia about the centre of mass, 2D a number [kg m2 per m], "
                                              "3D three principal moments along the world axes at t = 0 or a "
                                              "3x3 matrix; default from the geometry and the mass.",
        types=("free",)),
    Key("locked", "names", None, "-", "free: degrees of freedom held at zero velocity, any of `x`, `y`, `z` "
                                      "(translation) and `rx`, `ry`, `rz` (rotation about the world axes); 2D: "
                                      "`x`, `y`, `rz`. The constraint's reaction is in `walls.csv`.",
        types=("free",)),
    Key("hinge", "motion", None, "-", "free: a table `{point = [...], axis = [...]}`: the body turns about the "
                                      "axis through `point` [m] only (3D `axis` required, any length > 0; 2D the "
                                      "z axis, no `axis`). Not with `locked`.", types=("free",)),
    Key("spring", "motion", None, "-", "free: a table `{anchor = [...], stiffness = K, damping = C, "
                                       "rest_length = L, attachment = [...]}`: a linear spring-dashpot from the "
                                       "world point `anchor` [m] to the body point `attachment` (geometry as "
                                       "written; default the centre of mass), K [N/m; 2D N/m per m], C [N s/m] "
                                       "(default 0), L [m] (default: the initial length); it only pulls when "
                                       "longer than L (a mooring line) unless `compression = true`.",
        types=("free",)),
    Key("contact_stiffness_factor", "pos_float", 1.0, "-",
        "free: the body's contact with the other walls: springs at surface points s0/2 apart, each with "
        "f_c times the stiffness (2-50) of a fluid element scaled to its share of the surface.", types=("free",)),
    Key("contact_damping_factor", "nonneg_float", 0.5, "-",
        "free: damping of the body's contact as a fraction of critical (all its touching points together).",
        types=("free",)),
    Key("friction", "nonneg_float", 0.3, "-", "free: Coulomb friction coefficient mu_c of its contact with the other "
                                              "walls.", types=("free",)),
    Key("start_time", "nonneg_float", 0.0, "s", "The wall rests in its initial pose until this time (a free body is "
                                                "held, then released)."),
), required=False)


def _motion_keys(kind: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(required, optional) keys of a motion type, from MOTION: the required ones in schema order;
    the optional ones too, but the type's own keys before the shared ones."""
    taken = [k for k in MOTION.keys if not k.types or kind in k.types]
    required = tuple(k.name for k in taken if kind in k.required_by or k.default is REQUIRED)
    optional = [k for k in taken if k.name not in required]
    # a type's own keys first, then those it shares with some types, then those of every type
    return required, tuple(k.name for k in sorted(optional, key=lambda k: 2 if not k.types else len(k.types) > 1))


#: motion type -> (required keys, optional keys) of its `[walls.motion]` table
MOTION_KEYS = {kind: _motion_keys(kind) for kind in MOTION_TYPES}

SECTION_BY_NAME = {s.name: s for s in SECTIONS}

KIND_TEXT = {
    "name": "string (letters, digits, `_`, `-`)",
    "int": "integer",
    "pos_int": "integer >= 1",
    "float": "number",
    "pos_float": "number > 0",
    "nonneg_float": "number >= 0",
    "bool": "true/false",
    "choice": "string",
    "vec": "list of D numbers",
    "vec_bool": "list of D booleans",
    "points": "list of [x, y] pairs",
    "path": "string (file path)",
    "vec3": "list of 3 numbers",
    "pair": "list of 2 numbers",
    "table2": "list of [t, value] pairs",
    "motion": "table",
    "inertia": "number (2D) or list of 3 / 3x3 numbers (3D)",
    "angular": "number (free, 3D: list of 3)",
    "names": "list of strings",
}


def markdown() -> str:
    """The schema as Markdown tables (for the README and `taichi-sph schema`)."""
    out = []
    for s in SECTIONS + (MOTION,):
        head = f"[[{s.name}]]" if s.array else f"[{s.name}]"
        opt = "" if s.required else " (optional)"
        out.append(f"#### `{head}`{opt}\n\n{s.doc}\n")
        out.append("| key | type | unit | default | meaning |")
        out.append("|---|---|---|---|---|")
        for k in s.keys:
            if k.default is REQUIRED:
                default = "required by its type" if k.types else "required"
            elif k.default is None:
                default = "see meaning"
            else:
                default = f"`{str(k.default).lower() if isinstance(k.default, bool) else k.default}`"
            kind = KIND_TEXT[k.kind]
            if k.choices:
                kind += ": " + ", ".join(f"`{c}`" for c in k.choices)
            doc = k.doc
            if k.shapes:
                doc = f"({'/'.join(k.shapes)}) " + doc
            out.append(f"| `{k.name}` | {kind} | {k.unit} | {default} | {doc} |")
        out.append("")
    return "\n".join(out)
