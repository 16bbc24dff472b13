"""The numba decorators every kernel module compiles with (one place for their options).

- :data:`jit`: cached, releases the GIL, numpy's error model (a division by zero gives inf or NaN, which
  the steps' finiteness checks catch, instead of raising), and no C-callable wrapper: numba's cfunc
  wrapper is only used by a call through a function pointer, and the wrappers were a quarter of the
  machine code numba generated for the kernel.
- :data:`jit_sum`: the same for the small dense products of a step, loops the compiler may reorder (sums
  in any order, fused multiply-adds; no assumption about NaN or infinity, so the non-finite checks still
  see them). A 35×35 BLAS call costs more in its call and its result's allocation than in its arithmetic.
- :data:`jit_entry`: as :data:`jit` with the C-callable wrapper, for what is called through a pointer:
  the physics table's entries (:mod:`.kernel_table`) and the modal step (the step loop calls it).
"""

from __future__ import annotations

import warnings
from typing import Any

import numba
from numba.core.errors import NumbaExperimentalFeatureWarning

_COMMON: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy"}
_NO_CFUNC: dict[str, Any] = {"no_cfunc_wrapper": True}  # (a numba option its type stubs do not list)

# the steps call the rope physics through first-class functions (:mod:`.kernel_table`), which numba marks
# experimental and warns about at every compilation that uses them; the kernel's tests hold those paths
# to the numpy reference, so the warning is known and says nothing more
warnings.filterwarnings("ignore", message="First-class function type feature is experimental",
                        category=NumbaExperimentalFeatureWarning)  # fmt: skip

jit = numba.njit(**_COMMON, **_NO_CFUNC)
jit_sum = numba.njit(**_COMMON, **_NO_CFUNC, fastmath={"reassoc", "contract"})
jit_entry = numba.njit(**_COMMON)
#: for the structref constructors (kernel.kernel_ref, kernel_table.physics_table), called from Python only
jit_constructor = numba.njit(cache=True, **_NO_CFUNC)
