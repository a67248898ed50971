"""What has passed each open boundary, cumulative since t = 0 (host side, float64).

Per patch: ``elements`` (net count: inlets in, outlets out), ``mass`` [kg] (2D: kg per m
depth) = elements x m, ``volume`` [m^3] (2D: m^2 per m) = sum m / rho at the crossing, and
with the thermal model ``enthalpy`` [J] = sum m c_p (T - T_ref) at the crossing, T_ref the
fluid's initial temperature (``Constants.t_ref``): d/dt sum m c_p (T - T_ref) over the fluid
= enthalpy in - out + wall heat + the conduction across the patches, which
:mod:`.patch_heat` gives as a rate (boundaries.csv ``<name>.conduction``). (Against T_ref,
not 0 K, so that the inlets' smooth count below, which runs ahead of or behind the whole
elements by a fraction of a layer, shifts the balance by that fraction of m c_p (T_in -
T_ref) only.) The flows of ``boundaries.csv`` are the differences of these between two rows
over the time between them.

An inlet's lattice crosses its patch a whole layer at a time, every d_n / U, so the count
of an inlet jumps; its mass, volume and enthalpy add the part of the buffer in progress
(:meth:`OpenBoundaries.inlet_progress`, less its value at t = 0), which makes them grow
smoothly at the inflow's rate: a flow between two rows closer than d_n / U is then right too.
"""

from __future__ import annotations

import numpy as np

from .patches import INLET


class Balance:
    def __init__(self, openings, patches, consts, params):
        self.openings = openings
        self.patches = list(patches)
        self.consts = consts
        self.params = params
        self.reset()

    def reset(self) -> None:
        n = len(self.patches)
        self.volume = np.zeros(n)
        self.enthalpy = np.zeros(n)
        self._counted = np.zeros(n, np.int64)  # elements at the last take
        self.progress0 = self.openings.inlet_progress()  # the inlets' buffers at t = 0

    def take(self) -> None:
        """Move the device's sums since the last call into the cumulative values."""
        vol, temp = self.openings.take_sums()
        count = self.openings.count.to_numpy().astype(np.int64)
        self.volume += vol
        if self.consts.thermal:
            cp = self.params.value("cp")
            self.enthalpy += self.consts.mass * cp * temp
        self._counted = count

    def totals(self) -> dict:
        """{name: {"elements", "mass", "volume"(, "enthalpy")}} cumulative now."""
        self.take()
        moving = self.openings.inlet_progress() - self.progress0
        m = self.consts.mass
        out = {}
        for k, p in enumerate(self.patches):
            row = {"elements": int(self._counted[k]), "mass": float((self._counted[k] + moving[k, 0]) * m),
                   "volume": float(self.volume[k] + moving[k, 1])}
            if self.consts.thermal:
                cp = self.params.value("cp")
                row["enthalpy"] = float(self.enthalpy[k] + m * cp * moving[k, 2])
            out[p.name] = row
        return out

    def mass_in_out(self) -> tuple[float, float]:
        """(mass in through the inlets, mass out through the outlets) [kg] since t = 0, in
        whole elements."""
        self.take()
        m = self.consts.mass  # whole elements: what the fluid's mass counts
        m_in = sum(int(self._counted[k]) * m for k, p in enumerate(self.patches) if p.kind == INLET)
        m_out = sum(int(self._counted[k]) * m for k, p in enumerate(self.patches) if p.kind != INLET)
        return m_in, m_out

    def save(self) -> dict:
        self.take()
        return {"volume": self.volume.copy(), "enthalpy": self.enthalpy.copy(), "counted": self._counted.copy(),
                "progress0": self.progress0.copy()}

    def restore(self, arrays: dict) -> None:
        self.volume = np.asarray(arrays["volume"], float).copy()
        self.enthalpy = np.asarray(arrays["enthalpy"], float).copy()
        self._counted = np.asarray(arrays["counted"], np.int64).copy()
        self.progress0 = np.asarray(arrays["progress0"], float).copy()
