"""The wall laws and thermal wall types by name, with their traits: the schema's choices,
config's checks, the kernels' compile-time switches and per-wall flags (which corrections
apply), the time-step limits and the output fields' availability come from here.

No Taichi here (the schema imports it, and the CLI loads no Taichi before ``main``).  A new
tangential law is one :class:`WallLaw` entry below plus its stress in
:func:`taichi_sph.walls.wall_laws._wall_shear_stress` (the kernels dispatch on ``code``).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class WallLaw:
    """A tangential wall law (docs/walls.md (2-51)..(2-54)).

    - ``code``: the integer the kernels branch on
    - ``no_slip``: a shear force acts while d < h_t (the kernels compile the shear code only
      when some wall has such a law)
    - ``viscous_mirror``: beyond h_t, the wall diffusion correction adds the viscous force of
      the neighbours the wall cuts off (``method.wall_diffusion_correction``)
    - ``conduction_mirror``: the same for conduction on a fixed-temperature wall
    - ``floor_shear_limit``: the time step is bounded by the laminar shear at d = d_min
      (``wall_shear`` limit, fixed during a run); laws whose stiffness depends on the flow
      are bounded each step by the largest dF_t/dU of the contacts instead
    """

    name: str
    code: int
    no_slip: bool
    viscous_mirror: bool
    conduction_mirror: bool
    floor_shear_limit: bool


WALL_LAWS = {law.name: law for law in (
    WallLaw("free_slip", 0, no_slip=False, viscous_mirror=False, conduction_mirror=True,
            floor_shear_limit=False),  # no tangential force
    WallLaw("no_slip_laminar", 1, no_slip=True, viscous_mirror=True, conduction_mirror=True,
            floor_shear_limit=True),  # F_t = -mu A v_t / d_eff (2-51)
    WallLaw("no_slip_turbulent", 2, no_slip=True, viscous_mirror=False, conduction_mirror=False,
            floor_shear_limit=False),  # F_t = -rho u_tau^2 A v_t/|v_t|, log law (2-52..2-54)
)}

FREE_SLIP = WALL_LAWS["free_slip"].code
NO_SLIP_LAMINAR = WALL_LAWS["no_slip_laminar"].code
NO_SLIP_TURBULENT = WALL_LAWS["no_slip_turbulent"].code
LAW_CODES = {name: law.code for name, law in WALL_LAWS.items()}


@dataclass(frozen=True)
class ThermalWall:
    """A thermal wall type: ``heats`` when heat flows between wall and fluid (2-55)."""

    name: str
    code: int
    heats: bool


THERMAL_WALLS = {t.name: t for t in (
    ThermalWall("adiabatic", 0, heats=False),  # no heat flux
    ThermalWall("fixed_temperature", 1, heats=True),  # heat to the elements within h_t
)}
FIXED_TEMPERATURE = THERMAL_WALLS["fixed_temperature"].code
