"""The physics table: the rope physics the compiled steps call through function pointers.

numba links every compiled function a function calls into that function's own machine code, and
optimises and generates the code of all of it again there. The assembly, the forces, the Jacobian,
the tensions, the energy balance and the eigen-decompositions are most of the kernel's code, and
the modal step, the midpoint step and the acceleration each called them directly: each generated
that code once more, and none could compile before all of it had. The steps now call them through
the entries of one table, a numba structref of first-class functions (:data:`TABLE_FIELDS`, each
with its declared type). A step then compiles from the table's *type* alone: its code holds its own
arithmetic only, and it compiles in parallel with the physics it calls (:mod:`.warm_up`).

:func:`physics_table` builds the table once per process. Building it compiles (or loads from
numba's cache) each entry's function for its declared argument types, with no declared return type,
so the entries share the compilations of the plain calls from Python (``CompiledModel.matrices``
and the rest); it then checks each compiled return type against the declared one, which the steps
rely on.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from numba.core import types
from numba.experimental import structref

from liftsim_ros.physics.kernel import (
    KERNEL_REF_TYPE,
    assemble,
    nonlinear_force,
    nonlinear_jacobian,
    residual_force,
    tension_totals,
)
from liftsim_ros.physics.kernel_jit import jit_constructor
from liftsim_ros.physics.kernel_steps import block_eigh, generalized_eigh, step_balance

if TYPE_CHECKING:
    from collections.abc import Callable

    import numpy as np
    from numpy.typing import NDArray

    Array = NDArray[np.float64]


@structref.register
class PhysicsTableType(types.StructRef):
    """The numba type of :class:`PhysicsTable` (fields as :data:`TABLE_FIELDS`)."""

    def preprocess_fields(self, fields: Any) -> tuple[tuple[str, types.Type], ...]:
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class PhysicsTable(structref.StructRefProxy):
    """The compiled physics functions the steps call (:data:`TABLE_FIELDS`), as one numba structref."""

    if TYPE_CHECKING:  # (what the compiled code reads: the entries, as the kernel functions they hold)
        assemble: Callable[..., tuple[Array, Array, Array, Array, Array]]
        residual_force: Callable[..., Array]
        nonlinear_jacobian: Callable[..., Array]
        nonlinear_force: Callable[..., Array]
        tension_totals: Callable[..., Array]
        step_balance: Callable[..., tuple[bool, float, float, float]]
        block_eigh: Callable[..., tuple[Array, Array]]
        generalized_eigh: Callable[..., tuple[Array, Array, Array, int]]


def _array(ndim: int, dtype: types.Type = types.float64) -> types.Array:
    return types.Array(dtype, ndim, "C")


_D, _F, _I, _B = KERNEL_REF_TYPE, types.float64, types.int64, types.boolean
_A1, _A2, _AI = _array(1), _array(2), _array(1, types.int64)
#: the assembly at one frame: M, C, K, F and the boundary displacements
MATS_TYPE = types.Tuple((_A2, _A2, _A2, _A1, _A1))
_THREE2, _THREE1 = types.UniTuple(_A2, 3), types.UniTuple(_A1, 3)
#: the energy balance over a step: (a rope slack, residual J, energy J, work J)
_BALANCE = types.Tuple((_B, _F, _F, _F))

#: each entry: the kernel function and its numba function type
_ENTRIES: tuple[tuple[Any, types.FunctionType], ...] = (
    (assemble, types.FunctionType(MATS_TYPE(_D, _A2, _array(4), _F, _A2, _A1, _AI))),
    (residual_force, types.FunctionType(_A1(_D, _A2, _A2, _A2, _A2, _A1, _A1, _A1, _A1))),
    (nonlinear_jacobian, types.FunctionType(_A2(_D, _A2, _A1, _A1))),
    (nonlinear_force, types.FunctionType(_A1(_D, _A2, _A1, _A1))),
    (tension_totals, types.FunctionType(_A1(_D, _A2, _A1, _A1))),
    (step_balance, types.FunctionType(_BALANCE(_D, _array(3), *(_THREE2,) * 3, *(_THREE1,) * 4, _F))),
    (block_eigh, types.FunctionType(types.Tuple((_A1, _A2))(_A2, _A2, _AI, _AI))),
    (generalized_eigh, types.FunctionType(types.Tuple((_A1, _A2, _A2, _I))(_A2, _A2, _A2, _B, _F, _I))),
)
#: (name, numba function type) of each field: the name is its function's
TABLE_FIELDS: tuple[tuple[str, types.FunctionType], ...] = tuple((fn.py_func.__name__, ft) for fn, ft in _ENTRIES)
_FUNCTIONS: dict[str, Any] = {fn.py_func.__name__: fn for fn, _ in _ENTRIES}
structref.define_boxing(PhysicsTableType, PhysicsTable)
TABLE_TYPE = PhysicsTableType(list(TABLE_FIELDS))


@jit_constructor
def _new_table(
    assemble: Any, residual_force: Any, nonlinear_jacobian: Any, nonlinear_force: Any, tension_totals: Any,
    step_balance: Any, block_eigh: Any, generalized_eigh: Any,
) -> PhysicsTable:  # fmt: skip
    t = structref.new(TABLE_TYPE)  # type: ignore[call-arg,var-annotated]  # (a numba intrinsic)
    t.assemble = assemble
    t.residual_force = residual_force
    t.nonlinear_jacobian = nonlinear_jacobian
    t.nonlinear_force = nonlinear_force
    t.tension_totals = tension_totals
    t.step_balance = step_balance
    t.block_eigh = block_eigh
    t.generalized_eigh = generalized_eigh
    return t


#: the constructor's argument types (the fields', in order)
_TABLE_ARGS = tuple(ft for _, ft in TABLE_FIELDS)
_table: PhysicsTable | None = None


def compile_entry(name: str) -> None:
    """Compile (or load from numba's cache) the table entry ``name``'s function for its declared argument
    types; ``TypeError`` naming it if it returns another type than the table declares.

    Compiled for the argument types alone, as a plain call from Python compiles it: numba keys a cached
    function by the signature it was compiled for, the return type included when one is given, so a
    compile with the table's full signature would be a second one."""
    sig = dict(TABLE_FIELDS)[name].signature
    fn = _FUNCTIONS[name]
    args = tuple(sig.args)
    if args not in fn.overloads:
        fn.compile(args)
    got = fn.overloads[args].signature.return_type
    if got != sig.return_type:
        raise TypeError(f"physics table entry {name!r}: the compiled function returns {got}, the table declares "
                        f"{sig.return_type}")  # fmt: skip


def compile_table(names: tuple[str, ...] | None = None) -> None:
    """Compile (or load from numba's cache) the entries ``names`` (default: all) and the table's constructor,
    without building it."""
    for name, _ in TABLE_FIELDS:
        if names is None or name in names:
            compile_entry(name)
    if _TABLE_ARGS not in _new_table.overloads:
        _new_table.compile(TABLE_TYPE(*_TABLE_ARGS))


def physics_table() -> PhysicsTable:
    """The table (built once per process: every entry compiled or loaded from numba's cache, then checked)."""
    global _table
    if _table is None:
        compile_table()
        cres: Any = _new_table.overloads[_TABLE_ARGS]
        _table = cres.entry_point(*(fn for fn, _ in _ENTRIES))
    return _table
