"""The state providers of a Simulation's own parts (see :mod:`taichi_sph.checkpoint`): what
the next step reads, and what the read-outs show, so that a restored simulation steps on
bit for bit and reads out as it did.

- ``clock``: the host's time [s], steps and the next adaptive step [s];
- ``particles``: the capacity [elements] (checked on restore), ``n_active`` and every
  element array in the current order: x [m],
  v [m/s], a [m/s^2], rho [kg/m^3], drho [kg/(m^3 s)] (the rate at the last drift's
  midpoint, which the next density predictor uses: re-evaluating it would change the run),
  p [Pa], T - T_ref [K] (thermal model), id;
- ``stepper``: max|v| [m/s] and max|a| [m/s^2] of the last step, the largest |v| since the
  start (summary's Mach number), the last step's dt_out and half step [s] (load maps); with
  the Verlet integrator instead of the half step: the Verlet step count and the last step
  [s], and in ``particles`` v(n-1), rho(n-1) and dT/dt, which its next update reads;
- ``walls``: per wall the pose last sent to the device (rotation, translation, velocity
  field, torque reference point; a free body's state is in ``bodies``), the loads of the
  last step, the largest wall-shear rate [1/s] and each element's y+;
- ``openings`` (only with open boundaries): per patch the elements through it, seeded and
  removed, the next element id, the sums of the crossings since the last read and the
  cumulative volume and enthalpy on the host (:mod:`taichi_sph.openings.balance`); each
  element's zone is in ``particles``;
- ``bodies`` (only with free bodies): each body's centre of mass, velocity, rotation,
  angular velocity and momentum, the loads of the last evaluation (the next half kick's),
  the constraint reactions, whether it was released, and the contact loads on the walls.

Not saved, because each step recomputes it before reading it: the neighbour grid, the
midpoint densities, p/rho^2, dT/dt (midpoint integrator), the thin-wall samples.
"""

from __future__ import annotations

import numpy as np

from .checkpoint import FieldState
from .errors import CheckpointError


class Clock:
    """The host's clock of a Simulation: time [s], steps, the next adaptive step [s]."""

    KEYS = ("time_s", "steps", "time_step_s")

    def __init__(self, sim):
        self.sim = sim

    def save(self) -> dict:
        return {"time_s": np.float64(self.sim.time), "steps": np.int64(self.sim.steps),
                "time_step_s": np.float64(self.sim._dt)}

    def restore(self, arrays: dict) -> None:
        for key in self.KEYS:
            if key not in arrays:
                raise CheckpointError(f"'{key}': missing")
        self.sim.time = float(arrays["time_s"])
        self.sim.steps = int(arrays["steps"])
        self.sim._dt = float(arrays["time_step_s"])


class WallState:
    """The walls: poses on the device (:meth:`WallHost.pose_state`), loads, y+."""

    def __init__(self, walls, count):
        inter = walls.interaction
        self.walls = walls
        loads = {} if inter is None else {"loads": inter.loads, "max_rate": inter.max_rate}
        elements = {"y_plus": inter.y_plus} if inter is not None and inter.no_slip else {}
        self.fields = FieldState(loads, elements, count)

    def save(self) -> dict:
        return {**self.walls.pose_state(), **self.fields.save()}

    def restore(self, arrays: dict) -> None:
        self.walls.restore_pose_state(arrays)
        self.fields.restore(arrays)


class OpeningState:
    """The open boundaries' counters on the device and the balance on the host."""

    HOST = ("volume", "enthalpy", "counted", "progress0")

    def __init__(self, balance, fields):
        self.balance = balance
        self.fields = fields

    def save(self) -> dict:
        host = self.balance.save()  # takes the device's sums first
        return {**self.fields.save(), **{f"balance_{k}": v for k, v in host.items()}}

    def restore(self, arrays: dict) -> None:
        for key in self.HOST:
            if f"balance_{key}" not in arrays:
                raise CheckpointError(f"'balance_{key}': missing")
        self.fields.restore({k: v for k, v in arrays.items() if not k.startswith("balance_")})
        self.balance.restore({k: arrays[f"balance_{k}"] for k in self.HOST})


def own_providers(sim) -> dict:
    """{name: provider} of a Simulation's parts, in the order they are saved and restored."""
    st, stp = sim.state, sim.stepper
    count = lambda: int(st.n_active[None])  # noqa: E731
    elements = {"x": st.x, "v": st.v, "a": st.a, "rho": st.rho, "drho": st.drho, "p": st.p, "id": st.id}
    if sim.thermal:
        elements["T"] = st.T
    stepping = {"max_speed": stp.max_speed, "max_accel": stp.max_accel, "dt_out": stp.dt_out,
                "max_speed_seen": stp.max_speed_seen}
    if stp.verlet:  # the history and the rates the next step starts from
        elements.update(v_prev=st.v_prev, rho_prev=st.rho_prev, **({"dTdt": st.dTdt} if sim.thermal else {}))
        stepping.update(verlet_steps=stp.verlet_steps, dt_prev=stp.dt_prev)
    else:
        stepping["half_dt"] = stp.midpoint.half_dt
    bodies = {"bodies": sim.walls.bodies} if sim.walls.bodies else {}
    if sim.openings is not None:
        ob = sim.openings
        elements["zone"] = st.zone
        bodies["openings"] = OpeningState(sim.balance, FieldState(
            {"count": ob.count, "created": ob.created, "removed": ob.removed, "vol_sum": ob.vol_sum,
             "temp_sum": ob.temp_sum, "next_id": ob.next_id, "pending": ob.pending}))
    return {
        "clock": Clock(sim),
        "particles": FieldState({"n_active": st.n_active}, elements, count, constants={"capacity": st.capacity}),
        "stepper": FieldState(stepping),
        "walls": WallState(sim.walls, count),
        **bodies,
    }
