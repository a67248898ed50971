"""The fluid's equations, one class per term (PySPH's equation classes), and the scheme
that composes them into the step's loops.

- :mod:`.eos`         equation of state p(rho): Tait, linear
- :mod:`.continuity`  continuity and delta-SPH density diffusion (drho/dt pair terms)
- :mod:`.momentum`    pressure, Morris viscosity, artificial viscosity (dv/dt pair terms) and
  gravity (a body term)
- :mod:`.conduction`  Cleary-Monaghan conduction (dT/dt pair term)
- :mod:`.pair`        what a pair term receives (x_ij, r^2, grad W factor, v_ij, densities)
- :mod:`.scheme`      the weakly compressible scheme: which terms a case needs, and the
  neighbour loops that sum them (``for t in ti.static(terms)``: the code stays fused)

A term is a ``@ti.data_oriented`` class with ``pair(i, j, pair)`` returning its
contribution (a density rate [kg/(m^3 s)], an acceleration [m/s^2] or a temperature rate
[K/s]) or ``element(i)`` for a per-element term.  A new term is one class and one line in
:meth:`.scheme.WeaklyCompressibleScheme.terms_for`.
"""
