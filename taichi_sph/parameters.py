"""Parameters apart from state (warp.sim's Model/State split).

- :class:`Constants`: numbers fixed at build (dimension, element size and mass, kernel
  lengths, equation of state); kernels fold them in as compile-time constants.
- :class:`Parameters`: runtime parameters in two Taichi structs, filled from the case and
  refilled by ``Simulation.set`` without recompiling anything: ``fluid[None]`` (viscosity,
  sound speed, delta-SPH, artificial viscosity, gravity, heat capacity and conductivity) and
  ``wall[w]`` per wall (spring, laws, heat).
"""

from __future__ import annotations

from dataclasses import dataclass

import taichi as ti

from .walls.law_registry import LAW_CODES, THERMAL_WALLS, WALL_LAWS
from .walls.wall_laws import thermal_sublayer_y_plus

ETA2_FACTOR = 0.01  # eta^2 = 0.01 h^2 keeps the 1/r^2 terms finite, Monaghan (1992) / Morris et al. (1997)
COINCIDENT_FACTOR = 1e-6  # pairs closer than this times h are skipped (no direction)


@dataclass(frozen=True)
class Constants:
    """Build-time constants of a run (SI units)."""

    dim: int
    element_size: float  # s0 [m]
    mass: float  # element mass rho0 s0^D [kg] (2D: kg per m depth)
    rho0: float  # reference density [kg/m^3]
    h: float  # smoothing length [m]
    radius: float  # kernel support radius [m]
    eos: str  # "tait" | "linear"
    tait_exponent: float  # gamma [-]
    lattice_moment: float  # -(second moment) of the diffusion operators on the initial lattice [-]
    thermal: bool  # the thermal model is on
    t_ref: float  # temperatures are stored relative to this [K]

    @property
    def eta2(self) -> float:
        """eta^2 [m^2]."""
        return ETA2_FACTOR * self.h ** 2

    @property
    def r_min2(self) -> float:
        """Squared distance [m^2] below which a pair is skipped."""
        return (COINCIDENT_FACTOR * self.h) ** 2

    @property
    def diffusion_scale(self) -> float:
        """1 / lattice moment: the Morris viscosity and Cleary conduction sums weigh
        lattice_moment instead of 1 on the initial lattice (Wendland 2D: 0.963)."""
        return 1.0 / self.lattice_moment

    @property
    def area(self) -> float:
        """Face area of an element at a wall A = s0^(D-1) [m^2] (2D: m per m depth)."""
        return self.element_size ** (self.dim - 1)


@ti.data_oriented
class Parameters:
    """Runtime parameters as Taichi structs (see the module docstring)."""

    def __init__(self, dim: int, real, n_walls: int):
        self.fluid = ti.Struct.field({
            "mu": real,  # dynamic viscosity [Pa s]
            "c": real,  # sound speed [m/s]
            "delta": real,  # delta-SPH coefficient [-]
            "alpha": real,  # artificial viscosity [-]
            "gravity": ti.types.vector(dim, real),  # [m/s^2]
            "cp": real,  # specific heat [J/(kg K)]
            "k_heat": real,  # thermal conductivity [W/(m K)]
        }, shape=())
        self.wall = ti.Struct.field({
            "fk": real,  # stiffness factor f_k (2-50) [-]
            "fd": real,  # damping factor f_d [-]
            "hn": real,  # h_n = f_n s0 [m]
            "law": ti.i32,  # tangential law code (law_registry)
            "ht": real,  # h_t = f_t s0 [m]
            "dmin": real,  # d_min [m]
            "kappa": real,  # von Karman constant [-]
            "E": real,  # log-law constant [-]
            "ypv": real,  # y+_v [-]
            "ks": real,  # sand-grain roughness k_s [m]
            "viscous_mirror": ti.i32,  # 1: the diffusion correction adds the cut-off viscous force
            "conduction_mirror": ti.i32,  # 1: ... and the cut-off conduction (law_registry traits)
            "thermal": ti.i32,  # thermal wall code (law_registry)
            "T": real,  # T_w - T_ref [K]
            "prw": real,  # wall Prandtl number Pr_w [-]
            "ypt": real,  # y+_T where the two T+ branches meet [-]
        }, shape=max(1, n_walls))

    def fill(self, consts: Constants, fluid, method, wall_configs) -> None:
        """From the validated config sections ([fluid], [method], [[walls]])."""
        f = self.fluid
        f.mu[None] = fluid.viscosity
        f.c[None] = fluid.sound_speed
        f.delta[None] = method.delta_sph
        f.alpha[None] = method.artificial_viscosity
        f.gravity[None] = list(fluid.gravity)
        if consts.thermal:
            f.cp[None] = fluid.specific_heat
            f.k_heat[None] = fluid.thermal_conductivity
        for k, wc in enumerate(wall_configs):
            for name, value in self._wall_values(consts, fluid, wc).items():
                getattr(self.wall, name)[k] = value

    @staticmethod
    def _wall_values(consts: Constants, fluid, wc) -> dict:
        s0 = consts.element_size
        heated = consts.thermal and THERMAL_WALLS[wc.thermal_boundary_type].heats
        ypt = 0.0
        if heated and wc.boundary_type == "no_slip_turbulent":
            pr = fluid.viscosity * fluid.specific_heat / fluid.thermal_conductivity
            ypt = thermal_sublayer_y_plus(pr, wc.wall_prandtl_number, wc.kappa, wc.log_law_e)
        law = WALL_LAWS[wc.boundary_type]
        return {
            "viscous_mirror": int(law.viscous_mirror), "conduction_mirror": int(law.conduction_mirror),
            "fk": wc.stiffness_factor, "fd": wc.damping_factor, "hn": wc.normal_distance_factor * s0,
            "law": LAW_CODES[wc.boundary_type], "ht": wc.tangential_distance_factor * s0,
            "dmin": wc.distance_floor_factor * s0, "kappa": wc.kappa, "E": wc.log_law_e,
            "ypv": wc.viscous_sublayer_y_plus, "ks": wc.roughness,
            "thermal": THERMAL_WALLS[wc.thermal_boundary_type].code,
            "T": (wc.temperature - consts.t_ref) if wc.temperature is not None else 0.0,
            "prw": wc.wall_prandtl_number, "ypt": ypt,
        }

    def value(self, name: str) -> float:
        """A fluid parameter on the host, e.g. ``value("c")``."""
        return float(getattr(self.fluid, name)[None])
