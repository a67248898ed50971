"""The warnings about a case that a build or ``taichi-sph info`` prints before it runs
(the derived numbers are :mod:`.plan`'s)."""

from __future__ import annotations

import numpy as np

from .walls.law_registry import THERMAL_WALLS

FAST_WALL_MACH = 0.1  # a wall moving faster than this fraction of the sound speed is warned about


def case_warnings(cfg, limits: dict) -> list[str]:
    """Warnings about the case: fast walls, a fixed step above one of the time-step
    `limits` [s] at rest, thermal keys without the thermal model, frames only at the ends,
    the moment correction without the pressure correction."""
    out = []
    for w in cfg.walls:
        if w.motion is not None:
            vmax = w.motion.max_speed(np.asarray(cfg.domain.min), np.asarray(cfg.domain.max))
            if vmax > FAST_WALL_MACH * cfg.fluid.sound_speed:
                out.append(f"{cfg.source}: [[walls]] '{w.name}' motion: the wall moves at up to "
                           f"{vmax:.3g} m/s within the domain, over {FAST_WALL_MACH:g} of the sound speed "
                           f"({cfg.fluid.sound_speed:g} m/s): raise sound_speed")
    name, smallest = min(limits.items(), key=lambda kv: kv[1])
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
    if cfg.method.wall_moment_correction and not cfg.method.wall_pressure_correction:
        out.append(f"{cfg.source}: [method] wall_moment_correction: no effect while wall_pressure_correction "
                   f"is false (it renormalises that correction's pressure force)")
    return out
