"""The added-mass matrix M_A of the paper (Table III), paper body frame."""
import numpy as np


def added_mass_matrix(l11, l22, l33, l44, l55, l66, l26, l35):
    """Return the symmetric 6x6 M_A for nu = (u, v, w, p, q, r), SI units.

    Couplings as in F_HI: M_A[v, r] = M_A[r, v] = l26 (kg m),
    M_A[w, q] = M_A[q, w] = l35 (kg m).
    """
    ma = np.diag([l11, l22, l33, l44, l55, l66]).astype(float)
    ma[1, 5] = ma[5, 1] = l26
    ma[2, 4] = ma[4, 2] = l35
    return ma
