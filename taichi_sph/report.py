"""What a built simulation tells its user before it runs: the warnings about its case and
the derived numbers that ``taichi-sph info`` prints.  Reads a Simulation, changes nothing."""

from __future__ import annotations

import numpy as np

from . import backend
from .walls.contact import stiffness
from .walls.law_registry import THERMAL_WALLS
from .walls.wall_laws import p_function

FAST_WALL_MACH = 0.1  # a wall moving faster than this fraction of the sound speed is warned about


def case_warnings(sim) -> list[str]:
    """Warnings about the case as built: fast walls, a fixed step above a limit, thermal keys
    without the thermal model, frames only at the ends."""
    cfg = sim.config
    out = []
    for w in cfg.walls:
        if w.motion is not None:
            vmax = w.motion.max_speed(np.asarray(cfg.domain.min), np.asarray(cfg.domain.max))
            if vmax > FAST_WALL_MACH * cfg.fluid.sound_speed:
                out.append(f"{cfg.source}: [[walls]] '{w.name}' motion: the wall moves at up to "
                           f"{vmax:.3g} m/s within the domain, over {FAST_WALL_MACH:g} of the sound speed "
                           f"({cfg.fluid.sound_speed:g} m/s): raise sound_speed")
    lim = sim.stepper.time_step_limits(cfg.method.time_step_factor, 0.0, float(np.linalg.norm(cfg.fluid.gravity)),
                                       cfg.walls)
    name, smallest = min(lim.items(), key=lambda kv: kv[1])
    if cfg.method.fixed_time_step is not None and cfg.method.fixed_time_step > smallest:
        out.append(f"{cfg.source}: [method] fixed_time_step = {cfg.method.fixed_time_step:g} s exceeds the "
                   f"{name} limit {smallest:.3g} s at rest: the run is likely to blow up")
    if cfg.case.end_time < cfg.case.output_interval:
        out.append(f"{cfg.source}: [case] output_interval ({cfg.case.output_interval:g} s) is longer than "
                   f"end_time ({cfg.case.end_time:g} s): frames at the start and the end only")
    if not cfg.thermal.enabled:
        where = [f"[[walls]] '{w.name}' thermal_boundary_type" for w in cfg.walls
                 if THERMAL_WALLS[w.thermal_boundary_type].heats]
        where += [f"[[fluid_blocks]] #{k + 1} temperature" for k, b in enumerate(cfg.fluid_blocks)
                  if b.temperature is not None]
        if where:
            out.append(f"{cfg.source}: {', '.join(where)}: no effect while [thermal] enabled is false")
    return out


def info(sim) -> dict:
    """Derived numbers of the case (what `taichi-sph info` prints)."""
    cfg = sim.config
    real_bytes = 4 if backend.precision() == "f32" else 8
    lim = sim.stepper.time_step_limits(cfg.method.time_step_factor, 0.0, float(np.linalg.norm(cfg.fluid.gravity)),
                                       cfg.walls)
    particle_bytes = sim.state.bytes_per_particle(real_bytes) + sim.grid.bytes_per_particle()
    return {
        "case": cfg.case.name,
        "dimension": sim.dim,
        "backend": sim.backend,
        "precision": backend.precision(),
        "particles": sim.n_initial,
        "element_size_m": sim.element_size,
        "element_mass_kg": sim.mass,
        "kernel": cfg.method.kernel,
        "smoothing_length_m": sim.kernel.h,
        "kernel_radius_m": sim.kernel.radius,
        "cells": list(sim.grid.n),
        "time_step_limits_s": lim,
        "time_step_s": cfg.method.fixed_time_step or min(lim.values()),
        "fixed_time_step": cfg.method.fixed_time_step is not None,
        "wall_stiffness": {w.name: wall_stiffness(cfg, w.name) for w in cfg.walls},
        "wall_fields": {w.name: w.field_report() for w in sim.wall_geometry},
        "wall_laws": {w.name: wall_law_text(sim, k) for k, w in enumerate(cfg.walls)},
        "thermal": thermal_info(cfg),
        "memory_bytes": {
            "particles": particle_bytes * sim.n_initial,
            "per_particle": particle_bytes,
            "cells": (2 * sim.grid.num_cells + 3) * 4,
            "walls": sim.walls.device.bytes(real_bytes),
        },
    }


def wall_law_text(sim, k: int) -> str:
    """One line on wall k's tangential law and thermal type."""
    w = sim.config.walls[k]
    thermal = bool(sim.config.thermal.enabled)
    text = w.boundary_type
    turbulent = w.boundary_type == "no_slip_turbulent"
    if turbulent:
        text += f" (kappa {w.kappa:g}, E {w.log_law_e:g}, y+_v {w.viscous_sublayer_y_plus:g}"
        text += f", k_s {w.roughness:g} m)" if w.roughness > 0 else ", smooth)"
    if thermal and THERMAL_WALLS[w.thermal_boundary_type].heats:
        text += f", fixed temperature {w.temperature:g} K"
        if turbulent:
            text += (f" (Pr_w {w.wall_prandtl_number:g}, "
                     f"P = {p_function(prandtl(sim.config), w.wall_prandtl_number, w.kappa):.4g}, "
                     f"y+_T = {float(sim.params.wall.ypt[k]):.4g})")
    elif thermal:
        text += ", adiabatic"
    return text


def prandtl(cfg) -> float:
    """Pr = mu c_p / k of the fluid [-]."""
    fl = cfg.fluid
    return fl.viscosity * fl.specific_heat / fl.thermal_conductivity


def thermal_info(cfg):
    """None without the thermal model, else Pr and the thermal diffusivity [m2/s]."""
    if not cfg.thermal.enabled:
        return None
    fl = cfg.fluid
    return {"prandtl": prandtl(cfg), "diffusivity_m2_s": fl.thermal_conductivity / (fl.density * fl.specific_heat)}


def wall_stiffness(cfg, name: str) -> float:
    """K of eq. (2-50) at the reference density [N/m (3D), N/m per m (2D)]."""
    w = next(w for w in cfg.walls if w.name == name)
    return stiffness(w.stiffness_factor, cfg.fluid.density, cfg.fluid.sound_speed, cfg.method.element_size,
                     cfg.case.dimension)
