"""What the neighbour loops hand to a pair term: the pair's geometry and the quantities
most terms share, computed once per pair."""

import taichi as ti


def pair_type(dim: int):
    """The struct of one pair (i, j) with x_ij = x_i - x_j:

    - ``xij`` [m], ``r2`` = |x_ij|^2 [m^2], ``inv`` = 1 / (r^2 + eta^2) [1/m^2]
    - ``f``: grad_i W_ij = f x_ij [1/m^(D+2)]
    - ``vij`` = v_i - v_j [m/s]
    - ``rho_i``, ``rho_j`` [kg/m^3] (in the density loop: at the drift's midpoint)
    """
    vec = ti.types.vector(dim, float)
    return ti.types.struct(xij=vec, r2=float, inv=float, f=float, vij=vec, rho_i=float, rho_j=float)
