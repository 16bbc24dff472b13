"""The blocks of degrees of freedom the linear model never couples, for the modal stepper's eigenbasis.

In M, C and K, whatever the frame, each rope section's modes in one plane couple only among themselves
(and the vertical DOFs among themselves): the assembly's patterns, constants and vertical block have no
entry between two such blocks. Only the stretching Jacobian of the nonlinear model couples them (its
rank is the number of rope sections). The modal stepper needs an M̄-orthonormal basis and diagonal Ω²
and D for its propagator, nothing more: whatever the basis leaves out of Ω² and D stays in its modal
load g and is iterated with the rest of the residual (see docs/model.md, "The stepper"). Decomposing each
block's part of the tangent operator (its own share of the stretching Jacobian included) instead of the
whole operator replaces one n×n eigenproblem per step by a few of size N.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

if TYPE_CHECKING:
    from liftsim_ros.physics.model import RopeCarModel

IntArray = NDArray[np.int64]


def dof_blocks(model: RopeCarModel) -> tuple[IntArray, IntArray]:
    """(starts, dofs): block b holds the DOFs ``dofs[starts[b]:starts[b + 1]]`` (ascending); blocks in the
    order of their first DOF. From the structure of every possible assembly (patterns, constant parts and
    the vertical block), not from one frame's values."""
    n, ne = model.n_dof, model.n_ext
    linked = (model._M0 != 0.0) | (model._C0 != 0.0) | (model._K0 != 0.0)
    for pattern in (model.pattern_M, model.pattern_C, model.pattern_K):
        linked |= np.any(pattern.reshape(-1, n, ne)[:, :, :n] != 0.0, axis=0)
    vb, nv = model.vert_base, model.n_vert
    linked[vb : vb + nv, vb : vb + nv] = True
    _, label = connected_components(csr_matrix(linked), directed=False)
    # renumber the blocks by their first DOF (connected_components numbers them so already; made explicit)
    first: dict[int, int] = {}
    for dof, b in enumerate(label):
        first.setdefault(int(b), dof)
    order = sorted(first, key=first.__getitem__)
    dofs = np.concatenate([np.flatnonzero(label == b) for b in order]).astype(np.int64)
    sizes = [int(np.count_nonzero(label == b)) for b in order]
    starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    return starts, dofs
