"""Small dense helpers of the compiled kernel, as loops (numba).

The kernel writes every product, sum and copy of its small matrices and vectors through these
instead of numpy's array expressions, ``@`` and slice assignment. Arithmetic is the same; what
changes is the compile. numba lowers each array expression into its own broadcasting loop with a
shape check that formats an error message, and each ``@`` into a BLAS call wrapper, for every
distinct combination of operand types; the kernel used ~60 of them, about a fifth of its cold
compile. A helper here compiles once per operand type and is shared by every call. At the kernel's
sizes (n ≤ ~70) the loops are as fast as BLAS: the call and the result's allocation cost more than
the arithmetic.

All operands are C-contiguous float64 arrays (a row of a C-contiguous array is one too); the
helpers do not check shapes, their callers' shapes are fixed by the model.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liftsim_ros.physics.kernel_jit import jit as _jit
from liftsim_ros.physics.kernel_jit import jit_sum as _jit_sum

Array = NDArray[np.float64]


@_jit_sum
def matmul(A: Array, B: Array) -> Array:
    """A B, a new array."""
    n, m, p = A.shape[0], A.shape[1], B.shape[1]
    out = np.zeros((n, p))
    for i in range(n):
        for k in range(m):
            a = A[i, k]
            if a != 0.0:
                for j in range(p):
                    out[i, j] += a * B[k, j]
    return out


@_jit_sum
def matmul_tn(A: Array, B: Array) -> Array:
    """Aᵀ B, a new array."""
    m, n, p = A.shape[0], A.shape[1], B.shape[1]
    out = np.zeros((n, p))
    for k in range(m):
        for i in range(n):
            a = A[k, i]
            if a != 0.0:
                for j in range(p):
                    out[i, j] += a * B[k, j]
    return out


@_jit_sum
def matmul_nt(A: Array, B: Array) -> Array:
    """A Bᵀ, a new array."""
    n, m, p = A.shape[0], A.shape[1], B.shape[0]
    out = np.empty((n, p))
    for i in range(n):
        for j in range(p):
            s = 0.0
            for k in range(m):
                s += A[i, k] * B[j, k]
            out[i, j] = s
    return out


@_jit_sum
def matvec(A: Array, x: Array) -> Array:
    """A x, a new array."""
    out = np.empty(A.shape[0])
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] = s
    return out


@_jit_sum
def matvec_t(A: Array, x: Array) -> Array:
    """Aᵀ x, a new array."""
    out = np.zeros(A.shape[1])
    for k in range(A.shape[0]):
        xk = x[k]
        for i in range(A.shape[1]):
            out[i] += A[k, i] * xk
    return out


@_jit
def transpose(A: Array) -> Array:
    """Aᵀ as a new C-contiguous array."""
    n, m = A.shape[0], A.shape[1]
    out = np.empty((m, n))
    for i in range(n):
        for j in range(m):
            out[j, i] = A[i, j]
    return out


@_jit
def symmetric_part(A: Array) -> Array:
    """(A + Aᵀ) / 2, a new array."""
    n = A.shape[0]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            out[i, j] = 0.5 * (A[i, j] + A[j, i])
    return out


@_jit
def lin2(a: float, A: Array, b: float, B: Array) -> Array:
    """a A + b B for two matrices of one shape, a new array."""
    out = np.empty((A.shape[0], A.shape[1]))
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            out[i, j] = a * A[i, j] + b * B[i, j]
    return out


@_jit
def add_scaled(out: Array, s: float, A: Array) -> None:
    """out += s A, two matrices of one shape, in place."""
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            out[i, j] += s * A[i, j]


@_jit
def add_block(out: Array, r0: int, c0: int, A: Array) -> None:
    """out[r0:r0+n, c0:c0+m] += A, in place."""
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            out[r0 + i, c0 + j] += A[i, j]


@_jit
def vlin2(a: float, x: Array, b: float, y: Array) -> Array:
    """a x + b y for two vectors of one size, a new array."""
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = a * x[i] + b * y[i]
    return out


@_jit
def vlin3(a: float, x: Array, b: float, y: Array, c: float, z: Array) -> Array:
    """a x + b y + c z for three vectors of one size, a new array."""
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = a * x[i] + b * y[i] + c * z[i]
    return out


@_jit
def add_into(out: Array, x: Array) -> None:
    """out += x, two vectors of one size, in place."""
    for i in range(x.size):
        out[i] += x[i]


@_jit
def copy_into(out: Array, x: Array) -> None:
    """out[:] = x, two vectors of one size."""
    for i in range(x.size):
        out[i] = x[i]


@_jit
def max_abs(x: Array) -> float:
    """max |x_i| (0 for an empty x; NaN if any is NaN)."""
    m = 0.0
    for i in range(x.size):
        a = abs(x[i])
        if a > m or a != a:
            m = a
            if a != a:
                break
    return m


@_jit
def max_abs_diff(x: Array, y: Array) -> float:
    """max |x_i − y_i| (NaN if any difference is NaN)."""
    m = 0.0
    for i in range(x.size):
        a = abs(x[i] - y[i])
        if a > m or a != a:
            m = a
            if a != a:
                break
    return m


@_jit
def all_finite(x: Array) -> bool:
    """Whether every x_i is finite."""
    for i in range(x.size):
        if not np.isfinite(x[i]):
            return False
    return True


@_jit
def vmin(x: Array) -> float:
    """min x_i of a non-empty x (NaN if any is NaN)."""
    m = x[0]
    for i in range(x.size):
        if x[i] < m or x[i] != x[i]:
            m = x[i]
            if m != m:
                break
    return m
