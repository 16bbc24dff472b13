"""The physics table (physics/kernel_table.py): the function types the steps are compiled against are the
compiled functions' own, and the steps through it compute what the direct calls compute."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numba.core import types

from liftsim_ros.physics import kernel as k
from liftsim_ros.physics import kernel_loop as kl
from liftsim_ros.physics import kernel_steps as ks
from liftsim_ros.physics import kernel_table as kt
from liftsim_ros.physics.warm_up import warm_model


def test_every_entry_is_compiled_for_the_types_the_table_declares() -> None:
    for name, ftype in kt.TABLE_FIELDS:
        kt.compile_entry(name)
        sig = ftype.signature
        cres = kt._FUNCTIONS[name].overloads[tuple(sig.args)]
        assert cres.signature.return_type == sig.return_type, name
        assert tuple(cres.signature.args) == tuple(sig.args), name


def test_an_entry_whose_function_returns_another_type_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    a1, a2 = types.Array(types.float64, 1, "C"), types.Array(types.float64, 2, "C")
    wrong = types.FunctionType(a2(k.KERNEL_REF_TYPE, a2, a1, a1))  # tension_totals returns a vector
    fields = tuple((n, wrong if n == "tension_totals" else t) for n, t in kt.TABLE_FIELDS)
    monkeypatch.setattr(kt, "TABLE_FIELDS", fields)
    want = r"'tension_totals'.*returns array\(float64, 1d, C\).*declares array\(float64, 2d"
    with pytest.raises(TypeError, match=want):
        kt.compile_entry("tension_totals")


def test_the_loop_declares_the_compiled_modal_steps_signature() -> None:
    model, _ = warm_model()
    cm = k.CompiledModel(model)
    kl.compile_step(cm.data)
    declared = kl.step_type(numba.typeof(cm.data)).signature
    compiled = ks.modal_step.overloads[tuple(declared.args)].signature
    assert compiled == declared
    assert declared.args[1] == kt.TABLE_TYPE


def test_the_acceleration_through_the_table_is_the_direct_calls_bit_for_bit() -> None:
    model, inputs = warm_model()
    cm = k.CompiledModel(model)
    rng = np.random.default_rng(7)
    for t in (0.0, 3.0, 7.5):
        fb, xi, car = k.frame_block(inputs.frame(t))
        q, v = 1e-3 * rng.standard_normal(model.n_dof), 1e-2 * rng.standard_normal(model.n_dof)
        got = ks.acceleration(cm.data, cm.fx, fb, xi, car, cm.cv, cm.cv_len, cm.cv_state, q, v)
        M, C, K, F, b = k.assemble(cm.data, fb, xi, car, cm.cv, cm.cv_len, cm.cv_state)
        r = k.residual_force(cm.data, fb, M, C, K, F, b, q, v)
        lu, piv = k.lu_factor(M)
        want = k.lu_solve(lu, piv, r)
        assert np.array_equal(got, want), t
        assert np.any(got != 0.0)


def test_the_table_is_built_once_per_process() -> None:
    assert kt.physics_table() is kt.physics_table()
    assert numba.typeof(kt.physics_table()) == kt.TABLE_TYPE
