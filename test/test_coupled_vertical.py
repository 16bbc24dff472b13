"""The seed-001 vertical structure carried by the rope model (physics/coupled_vertical.py)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics import vertical_nroping as vn
from liftsim_ros.physics.builders import LiftInputs, build_lift, lift_params
from liftsim_ros.physics.config import LiftCase, load_lift_case, parse_case
from liftsim_ros.physics.coupled_vertical import harmonised_vertical, lift_params_nroping
from liftsim_ros.physics.geometry import ShaftGeometry
from liftsim_ros.physics.kinematics import Stationary
from liftsim_ros.physics.model import RopeCarModel
from liftsim_ros.physics.stepper import simulate
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway

ROOT = Path(__file__).resolve().parent.parent
G = 9.81


@pytest.fixture(scope="module")
def case() -> LiftCase:
    return load_lift_case(ROOT / "config" / "highrise.yaml")


@pytest.fixture(scope="module")
def seed() -> vn.VerticalParams:
    return vn.load_vertical_params(ROOT / "config" / "vertical_1to1.yaml")


@pytest.fixture(scope="module")
def seed2() -> vn.VerticalParams:
    """2:1, a car pulley and a counterweight pulley, finite end terminals."""
    return vn.load_vertical_params(ROOT / "config" / "vertical_2to1.yaml")


def _inputs(case: LiftCase, ht: float, sway: HarmonicSway | None = None, roping: int = 1) -> LiftInputs:
    sway = sway or HarmonicSway(0.0, 0.3, 0.0, 0.25)
    shaft = ShaftGeometry(case.installation.geometry, roping)
    return LiftInputs(case, shaft, Stationary(ht), sway, CubicModeShape())


def _vertical_hz(model: RopeCarModel, inputs: LiftInputs) -> np.ndarray:
    mats, _ = model.matrices(inputs.frame(0.0))
    vb = model.vert_base
    w2 = sla.eigh(mats.K[vb:, vb:], mats.M[vb:, vb:], eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)


def _stiff(seed: vn.VerticalParams, k: float = 1e14) -> vn.VerticalParams:
    mounts = dataclasses.replace(
        seed.mounts, machine_stiffness_n_m=k, isolation_block_stiffness_n_m=k / seed.mounts.n_isolation_blocks
    )
    pas = dataclasses.replace(
        seed.passengers, body_stiffness_n_m=3 * k, shoe_stiffness_n_m=3 * k, floor_stiffness_n_m=3 * k
    )
    bb = dataclasses.replace(seed.brake_buffer, brake_stiffness_n_m=k)
    roping = dataclasses.replace(seed.roping, end_stiffness_car_n_m=math.inf, end_stiffness_cw_n_m=math.inf)
    return dataclasses.replace(seed, mounts=mounts, passengers=pas, brake_buffer=bb, roping=roping)


def test_end_coefficients_reproduce_the_integer_incidences(case):
    """The generalised incidence (coefficient matrices) gives bit-for-bit the thesis model."""
    base = lift_params(case, True)
    n_vert, n_sec = len(base.vertical_names), base.n_sections
    top, bot = np.zeros((n_vert, n_sec)), np.zeros((n_vert, n_sec))
    for i in range(n_sec):
        if base.vertical_top[i] >= 0:
            top[base.vertical_top[i], i] = 1.0
        if base.vertical_bot[i] >= 0:
            bot[base.vertical_bot[i], i] = 1.0
    gen = dataclasses.replace(base, vertical_top_coef=top, vertical_bot_coef=bot)
    m0, m1 = RopeCarModel(base), RopeCarModel(gen)
    inputs = _inputs(case, 84.0, HarmonicSway(0.3, 0.3, 0.1, 0.25))
    fr = inputs.frame(3.0)
    a, bnd = m0.matrices(fr)
    b, _ = m1.matrices(fr)
    rng = np.random.default_rng(1)
    x = m0.extended(rng.normal(scale=0.05, size=m0.n_dof), bnd)
    np.testing.assert_allclose(b.M, a.M, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.K, a.K, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(b.C, a.C, rtol=1e-9, atol=1e-6)
    np.testing.assert_array_equal(b.F, a.F)
    np.testing.assert_allclose(m1.nonlinear_force(fr, x), m0.nonlinear_force(fr, x), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(m1.nonlinear_jacobian(fr, x), m0.nonlinear_jacobian(fr, x), rtol=1e-12, atol=1e-6)


def test_brake_on_stiff_blocks_reduce_to_the_thesis_three_masses(case, seed):
    """Brake on, silent/isolation blocks and passengers rigid, no lumped rope mass: 1.074/5.3085/8.4475 Hz."""
    params = lift_params_nroping(case, _stiff(seed), False, sheave="held", lump_rope_mass=False)
    f = _vertical_hz(RopeCarModel(params), _inputs(case, 0.0))
    thesis_model = RopeCarModel(lift_params(case, False))
    f_thesis = _vertical_hz(thesis_model, _inputs(case, 0.0))
    print(f"coupled (stiff blocks) lowest three {np.round(f[:3], 5)} Hz; thesis model {np.round(f_thesis, 5)}")
    np.testing.assert_allclose(f[:3], [1.074, 5.3085, 8.4475], atol=1e-3)
    np.testing.assert_allclose(f[:3], f_thesis, rtol=1e-5)
    assert f[3] > 100.0  # the rest are the stiff elements


def _reference(
    case: LiftCase, seed: vn.VerticalParams, ht: float, brake: bool, safety_gear: bool = False
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]:
    """Independent assembly: seed 001's ``assemble`` (slings with their terminals and pulleys in
    series, masses, pulley inertias, mounts, passengers, brake, lumped sling mass and its element
    dampers, at the rope model's sling lengths n L_1, n L_4) plus the thesis compensating sheave on
    two separate compensating falls (half of each fall's mass lumped on each of its ends, dashpots
    2 ζ_long sqrt(k m_CS)). Returns names, M, C, K."""
    inst = case.installation
    n = seed.roping.ratio
    lengths = ShaftGeometry(inst.geometry, n).motion(ht, 0.0, 0.0).length_m
    vp = harmonised_vertical(seed, case)
    h = 1.0  # seed 001's car at y = 0 of a 1 m travel: l_f = s0f + n h, l_c = s0c
    vp = dataclasses.replace(
        vp,
        installation=dataclasses.replace(
            vp.installation, travel_m=h, s0_car_m=n * (lengths[0] - h), s0_cw_m=n * lengths[3]
        ),
    )
    sys = vn.assemble(vp, 0.0, brake_engaged=brake, emergency_engaged=safety_gear)
    l_f, l_c = vn.sling_lengths_m(vp, 0.0)
    assert (l_f, l_c) == pytest.approx((n * lengths[0], n * lengths[3]), rel=1e-12)
    n_dof = len(sys.dof_names)
    names = (*sys.dof_names, "y_cs_m")
    M, C, K = (np.zeros((n_dof + 1, n_dof + 1)) for _ in range(3))
    M[:n_dof, :n_dof], C[:n_dof, :n_dof], K[:n_dof, :n_dof] = sys.mass_kg, sys.damping_n_s_m, sys.stiffness_n_m
    fr, cw, cs = names.index("y_fr_m"), names.index("y_cw_m"), n_dof
    comp = inst.compensating
    ea = comp.count * comp.axial_stiffness_one_rope_n
    rho = comp.count * comp.mass_per_length_kg_m
    M[cs, cs] += inst.comp_sheave_kg
    for top, length in ((fr, lengths[1]), (cw, lengths[2])):
        b = np.zeros(n_dof + 1)
        b[top], b[cs] = 1.0, -1.0
        K += ea / length * np.outer(b, b)
        C += 2.0 * inst.vertical_damping_ratio * math.sqrt(ea / length * inst.comp_sheave_kg) * np.outer(b, b)
        M[top, top] += 0.5 * rho * length
        M[cs, cs] += 0.5 * rho * length
    return names, M, C, K


def _reference_hz(case: LiftCase, seed: vn.VerticalParams, ht: float, brake: bool) -> np.ndarray:
    _, M, _, K = _reference(case, seed, ht, brake)
    w2 = sla.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)


def test_vertical_matrices_equal_seed001_element_by_element(case, seed):
    """M, C and K of the coupled vertical block against the independent assembly (seed 001's
    element dampers included: the slings' 2 ς sqrt(k m_s) are the model's section dashpots)."""
    params = lift_params_nroping(case, seed, False)
    model = RopeCarModel(params)
    mats, _ = model.matrices(_inputs(case, 84.0).frame(0.0))
    vb = model.vert_base
    names, M, C, K = _reference(case, seed, 84.0, True)
    perm = [names.index(nm) for nm in params.vertical_names]
    sub = np.ix_(perm, perm)
    for got, ref in ((mats.M, M), (mats.C, C), (mats.K, K)):
        np.testing.assert_allclose(got[vb:, vb:], ref[sub], rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))


@pytest.mark.parametrize(("ht", "brake"), [(0.0, True), (84.0, True), (236.0, True), (84.0, False)])
def test_vertical_frequencies_equal_seed001(case, seed, ht, brake):
    params = lift_params_nroping(case, seed, False, sheave="held" if brake else "free")
    f = _vertical_hz(RopeCarModel(params), _inputs(case, ht))
    ref = _reference_hz(case, seed, ht, brake)
    print(f"ht = {ht} m, brake {brake}: coupled {np.round(f, 5)} Hz; seed-001 reference {np.round(ref, 5)}")
    np.testing.assert_allclose(f, ref, rtol=1e-6, atol=1e-6)


def test_modal_damping_option(case, seed):
    """damping='modal': ζ_long on every mode of the coupled vertical system."""
    params = lift_params_nroping(case, seed, False, damping="modal")
    model = RopeCarModel(params)
    mats, _ = model.matrices(_inputs(case, 84.0).frame(0.0))
    vb = model.vert_base
    M, C, K = (a[vb:, vb:] for a in (mats.M, mats.C, mats.K))
    w2, phi = sla.eigh(K, M)
    modal = phi.T @ C @ phi
    zeta = case.installation.vertical_damping_ratio
    np.testing.assert_allclose(np.diag(modal), 2 * zeta * np.sqrt(w2), rtol=1e-8)
    off = modal - np.diag(np.diag(modal))
    assert np.max(np.abs(off)) < 1e-8 * np.max(np.abs(modal))


def test_static_equilibrium_and_free_bodies(case, seed):
    """q = 0 is the static state (the quasi-static tensions carry the weights); an extra
    passenger weight ΔW loads the elements as free bodies of passengers, car, machine and
    sheave require (the sign conventions of the αR / y_MA incidences)."""
    params = lift_params_nroping(case, seed, True)
    model = RopeCarModel(params)
    inputs = _inputs(case, 84.0)
    x = np.zeros(2 * model.n_dof)
    np.testing.assert_allclose(model.rhs(0.0, x, inputs), 0.0, atol=1e-12)
    mats, _ = model.matrices(inputs.frame(0.0))
    vb, nv = model.vert_base, model.n_vert
    names = params.vertical_names
    d = {nm: i for i, nm in enumerate(names)}
    dw = 75.0 * G
    f = np.zeros(nv)
    f[d["y_pa_m"]] = -dw
    q = np.linalg.solve(mats.K[vb:, vb:], f)
    vp = harmonised_vertical(seed, case)
    k_pa = vp.passengers.count * vp.passengers.one_stiffness_n_m
    k_ca = vp.mounts.car_stiffness_n_m
    assert k_pa * (q[d["y_pa_m"]] - q[d["y_ca_m"]]) == pytest.approx(-dw, rel=1e-9)
    assert k_ca * (q[d["y_ca_m"]] - q[d["y_fr_m"]]) == pytest.approx(-dw, rel=1e-9)
    fr = inputs.frame(0.0)
    # tension changes, N: axial stiffness (ropes in series with the terminals) times the sling elongation
    u = q
    dT = model.axial_stiffness_n_m(fr) * (u @ model._top_coef - u @ model._bot_coef)
    assert dT[0] > 0.0  # the car side carries more
    # machine on its silent blocks: both suspension falls pull it down
    k_ma = vp.mounts.machine_stiffness_n_m
    assert k_ma * q[d["y_ma_m"]] == pytest.approx(-(dT[0] + dT[3]), rel=1e-9)
    # sheave rim: the brake holds the tension difference (car side pulls the rim down, cw side up)
    k_br = vp.brake_buffer.brake_stiffness_n_m
    assert k_br * q[d["alpha_r_m"]] == pytest.approx(-(dT[0] - dT[3]), rel=1e-9)
    # the whole lift hangs on the silent blocks (the compensating sheave is free): they take ΔW
    assert k_ma * q[d["y_ma_m"]] == pytest.approx(-dw, rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("roping", [1, 2])
def test_car_body_responds_at_twice_the_sway_frequency(case, seed, seed2, roping):
    """Sway at Ω drives the coupled vertical structure at 2Ω: the car body (on its isolation
    blocks) as well as the frame. Car parked at 84 m, a third of the thesis sway (as in
    test_physics_published's thesis-model check); 1:1 and 2:1."""
    c = case.with_options(n_modes=4, nonlinear=True, vertical=True, guides="on")
    sway = HarmonicSway(0.30, 0.30, 0.35 / 3.0, 0.25, ramp_s=10.0)
    model = RopeCarModel(lift_params_nroping(c, seed if roping == 1 else seed2, True))
    inputs = _inputs(c, 84.0, sway, roping=roping)
    res = simulate(model, inputs, 120.0, out_dt_s=0.05, dt_s=0.02)
    sel = res.t_s >= 40.0
    ca = model.vert_base + model.params.vertical_names.index("y_ca_m")
    x = res.q[sel, ca]
    x = (x - x.mean()) * np.hanning(x.size)
    spec = np.abs(np.fft.rfft(x))
    f = np.fft.rfftfreq(x.size, 0.05)
    peak = float(f[np.argmax(spec)])
    print(f"{roping}:1 car body vertical spectrum peak {peak:.4f} Hz, amplitude {np.ptp(res.q[sel, ca]) / 2:.3e} m")
    assert peak == pytest.approx(0.60, abs=0.013)


@pytest.mark.parametrize("roping", [1, 2])
def test_energy_conserved_undamped_stationary_linear(case, seed, seed2, roping):
    """Undamped, stationary, linear: the midpoint rule keeps ½ vᵀMv + ½ qᵀKq (1:1 and 2:1)."""
    c = case.with_options(n_modes=3, nonlinear=False, vertical=True, guides="on")
    p = lift_params_nroping(c, seed if roping == 1 else seed2, True)
    p = dataclasses.replace(
        p,
        lateral_damping_ratio=np.zeros_like(p.lateral_damping_ratio),
        vertical_extra_C=np.zeros_like(p.vertical_extra_C),
        vertical_section_damping=np.zeros_like(p.vertical_section_damping),
    )
    model = RopeCarModel(p)
    inputs = _inputs(c, 84.0, roping=roping)
    mats, _ = model.matrices(inputs.frame(0.0))
    assert np.max(np.abs(mats.C)) == 0.0
    rng = np.random.default_rng(7)
    q0 = np.zeros(model.n_dof)
    q0[model.vert_base :] = rng.normal(scale=1e-3, size=model.n_vert)
    q0[: model.vert_base] = rng.normal(scale=1e-2, size=model.vert_base)
    res = simulate(model, inputs, 5.0, out_dt_s=0.5, dt_s=0.01, q0=q0, method="midpoint")

    def energy(q, v):
        return 0.5 * v @ mats.M @ v + 0.5 * q @ mats.K @ q

    e = np.array([energy(q, v) for q, v in zip(res.q, res.v, strict=True)])
    print(f"energy {e[0]:.6e} J, max relative drift {np.max(np.abs(e / e[0] - 1)):.2e}")
    assert np.max(np.abs(e / e[0] - 1.0)) < 1e-6


def test_config_switch(tmp_path, case):
    doc = (ROOT / "config" / "highrise.yaml").read_text()
    import yaml

    data = yaml.safe_load(doc)
    data["scenario"]["model"]["vertical_model"] = "seed001"
    with pytest.raises(ConfigError, match="vertical_config"):
        parse_case(data, "x")
    data["scenario"]["model"]["vertical_config"] = str(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="vertical_config"):
        parse_case(data, "x")
    data["scenario"]["model"]["vertical_model"] = "seed002"
    with pytest.raises(ConfigError, match="vertical_model"):
        parse_case(data, "x")
    (tmp_path / "v.yaml").write_text((ROOT / "config" / "vertical_1to1.yaml").read_text())
    data["scenario"]["model"]["vertical_model"] = "seed001"
    data["scenario"]["model"]["vertical_config"] = "v.yaml"  # relative to the case file
    (tmp_path / "case.yaml").write_text(yaml.safe_dump(data))
    c = load_lift_case(tmp_path / "case.yaml")
    assert c.scenario.model.vertical_config == str(tmp_path / "v.yaml")
    model, _ = build_lift(c, Stationary(10.0), HarmonicSway(0.0, 0.3, 0.0, 0.25), CubicModeShape(), False)
    assert model.params.vertical_names[:3] == ("y_fr_m", "y_cs_m", "y_cw_m")
    assert model.n_vert == 7
    for key, value in (
        ("vertical_drive", "speed_controller"), ("speed_controller_bandwidth_hz", 2.0), ("vertical_safety_gear", True)
    ):
        thesis = yaml.safe_load(doc)
        thesis["scenario"]["model"][key] = value
        with pytest.raises(ConfigError, match=f"{key}.*needs vertical_model: seed001"):
            parse_case(thesis, "x")
    data["scenario"]["model"]["vertical_drive"] = "brake"
    (tmp_path / "case.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="vertical_drive = 'brake': must be one of held, free, speed_controller"):
        load_lift_case(tmp_path / "case.yaml")


# ---------------------------------------------------------------------------- n:1 roping, terminals, pulleys


@pytest.mark.parametrize(
    ("ht", "brake", "gear"), [(0.0, True, False), (84.0, True, False), (236.0, True, False), (84.0, False, False),
                              (0.0, False, True)]
)  # fmt: skip
def test_nroping_matrices_and_frequencies_equal_seed001(case, seed2, ht, brake, gear):
    """2:1 with a car and a counterweight pulley (stiffness from the axle, wrap π, inertia in
    M(1,1)) and finite end terminals: the coupled vertical block equals seed 001's assembly
    element by element, so do its natural frequencies; also with the car parked on its buffer /
    safety gear (``gear``, the k_EM, c_EM element on the frame)."""
    params = lift_params_nroping(case, seed2, False, sheave="held" if brake else "free", safety_gear=gear)
    model = RopeCarModel(params)
    mats, _ = model.matrices(_inputs(case, ht, roping=2).frame(0.0))
    vb = model.vert_base
    names, M, C, K = _reference(case, seed2, ht, brake, gear)
    perm = [names.index(nm) for nm in params.vertical_names]
    sub = np.ix_(perm, perm)
    for got, ref in ((mats.M, M), (mats.C, C), (mats.K, K)):
        np.testing.assert_allclose(got[vb:, vb:], ref[sub], rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))
    f = _vertical_hz(model, _inputs(case, ht, roping=2))
    w2 = sla.eigh(K, M, eigvals_only=True)
    ref_hz = np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)
    print(f"2:1 ht = {ht} m, brake {brake}, safety gear {gear}: coupled {np.round(f[:5], 4)} Hz; "
          f"seed 001 {np.round(ref_hz[:5], 4)}")
    np.testing.assert_allclose(f, ref_hz, rtol=1e-6, atol=1e-6)


def test_nroping_series_elements_soften_the_slings(case, seed2):
    """The terminals and pulleys are in series with the ropes: the slings' axial stiffness is
    1 / (n L / (n_R EA) + 1 / (n_R k_end) + 1 / k_pulley), below the bare ropes' n_R EA / (n L)."""
    params = lift_params_nroping(case, seed2, False)
    model = RopeCarModel(params)
    fr = _inputs(case, 84.0, roping=2).frame(0.0)
    k = model.axial_stiffness_n_m(fr)
    r = seed2.roping
    susp = case.installation.suspension
    pulley = {p.side: p.stiffness_n_m for p in r.diverter_pulleys}
    for i, side, k_end in ((0, "car", r.end_stiffness_car_n_m), (3, "cw", r.end_stiffness_cw_n_m)):
        rope = susp.count * susp.axial_stiffness_one_rope_n / (2.0 * fr.length_m[i])
        expect = 1.0 / (1.0 / rope + 1.0 / (susp.count * k_end) + 1.0 / pulley[side])
        assert k[i] == pytest.approx(expect, rel=1e-12)
        assert k[i] < rope
    comp = case.installation.compensating
    for i in (1, 2):
        assert k[i] == pytest.approx(comp.count * comp.axial_stiffness_one_rope_n / fr.length_m[i], rel=1e-12)


def test_nroping_rigid_travel_strains_no_sling(case, seed2):
    """Table 1, αR / y_FR = n in steady running: the rigid travel (αR, y_FR, y_CA, y_PA, y_CW) =
    (n, 1, 1, 1, −1) leaves both suspension slings' elongations at zero."""
    params = lift_params_nroping(case, seed2, False)
    names = params.vertical_names
    rigid = dict(zip(vn.dof_names(seed2), vn.rigid_travel_mode(seed2), strict=True))
    r = np.array([rigid.get(nm, 0.0) for nm in names])
    assert rigid["alpha_r_m"] == 2.0
    assert params.vertical_top_coef is not None and params.vertical_bot_coef is not None
    elong = r @ (params.vertical_top_coef - params.vertical_bot_coef)
    np.testing.assert_allclose(elong[[0, 3]], 0.0, atol=1e-15)
    assert abs(elong[1]) == 1.0  # the compensating ropes (1:1, not slipping round their sheave) are strained


def test_nroping_free_bodies(case, seed2):
    """2:1: an extra passenger weight ΔW is carried as the free bodies require. The car hangs in
    two falls (the frame takes 2 ΔT of the sling's tension change ΔT, less the compensating rope's
    share), the bedplate carries all four falls' tops, the brake the rim's tension difference."""
    params = lift_params_nroping(case, seed2, True)
    model = RopeCarModel(params)
    inputs = _inputs(case, 84.0, roping=2)
    fr = inputs.frame(0.0)
    x = np.zeros(2 * model.n_dof)
    np.testing.assert_allclose(model.rhs(0.0, x, inputs), 0.0, atol=1e-12)
    mats, _ = model.matrices(fr)
    vb, nv = model.vert_base, model.n_vert
    d = {nm: i for i, nm in enumerate(params.vertical_names)}
    dw = 75.0 * G
    f = np.zeros(nv)
    f[d["y_pa_m"]] = -dw
    q = np.linalg.solve(mats.K[vb:, vb:], f)
    vp = harmonised_vertical(seed2, case)
    dT = model.axial_stiffness_n_m(fr) * (q @ model._top_coef - q @ model._bot_coef)  # all ropes, N
    k_ca = vp.mounts.car_stiffness_n_m
    assert k_ca * (q[d["y_ca_m"]] - q[d["y_fr_m"]]) == pytest.approx(-dw, rel=1e-9)
    # frame: body load ΔW down, two falls of the car sling up, the compensating rope's change down
    assert 2.0 * dT[0] - dT[1] == pytest.approx(dw, rel=1e-9)
    k_ma = vp.mounts.machine_stiffness_n_m
    assert k_ma * q[d["y_ma_m"]] == pytest.approx(-2.0 * (dT[0] + dT[3]), rel=1e-9)
    k_br = vp.brake_buffer.brake_stiffness_n_m
    assert k_br * q[d["alpha_r_m"]] == pytest.approx(-(dT[0] - dT[3]), rel=1e-9)
    assert k_ma * q[d["y_ma_m"]] == pytest.approx(-dw, rel=1e-9)


def _slope_stretch_m(model: RopeCarModel, fr, x_ext: np.ndarray) -> np.ndarray:
    """S_i = ½ ∫ (V_z² + W_z²) dz of every section, by 64-point Gauss–Legendre on the
    basis's own derivative (chord + sines, written out here, not the model's A0)."""
    nm = model.params.n_modes
    a = x_ext[model.ext]  # (plane, section, [top, a_1..a_N, bottom])
    xg, wg = np.polynomial.legendre.leggauss(64)
    sg, wg = 0.5 * (xg + 1.0), 0.5 * wg
    k = np.arange(1, nm + 1)
    ones = np.ones((sg.size, 1))
    dphi = np.concatenate([-ones, np.pi * k * np.cos(np.pi * np.outer(sg, k)), ones], axis=1)
    us = a @ dphi.T  # dU/ds, (2, n_sec, n_s)
    return (us**2 * wg).sum(axis=(0, 2)) / (2.0 * fr.length_m)


@pytest.mark.parametrize("falls", [False, True])
def test_nroping_stretching_is_conservative(case, seed2, falls):
    """The stretching forces of the 2:1 model (slings n L long, terminals and pulleys in series) are
    −∇ of V = Σ ½ k_g δ_g², δ_g = (t_g − b_g)·u + Σ_{i in g} S_i over the falls of each sling
    (``falls``: the hitch falls are sections too, sharing the sling's tension), with k_g and S_i
    computed here independently; the model's Jacobian is the finite-difference derivative of its
    force."""
    c = case.with_options(n_modes=3, nonlinear=True, vertical=True, guides="on")
    shaft = ShaftGeometry(c.installation.geometry, 2, falls)
    params = lift_params_nroping(c, seed2, True, shaft=shaft)
    model = RopeCarModel(params)
    assert model.params.n_sections == (6 if falls else 4)
    inputs = LiftInputs(c, shaft, Stationary(84.0), HarmonicSway(0.3, 0.3, 0.1, 0.25), CubicModeShape(), True)
    fr = inputs.frame(2.0)
    _, bnd = model.matrices(fr)
    vb, nv = model.vert_base, model.n_vert
    r = seed2.roping
    susp, comp = c.installation.suspension, c.installation.compensating
    pulley = {p.side: p.stiffness_n_m for p in r.diverter_pulleys}
    L = fr.length_m
    k_ax = np.array(
        [
            1.0 / (2 * L[0] / (susp.count * susp.axial_stiffness_one_rope_n)
                   + 1.0 / (susp.count * r.end_stiffness_car_n_m) + 1.0 / pulley["car"]),
            comp.count * comp.axial_stiffness_one_rope_n / L[1],
            comp.count * comp.axial_stiffness_one_rope_n / L[2],
            1.0 / (2 * L[3] / (susp.count * susp.axial_stiffness_one_rope_n)
                   + 1.0 / (susp.count * r.end_stiffness_cw_n_m) + 1.0 / pulley["cw"]),
        ]
    )  # fmt: skip
    tb = params.vertical_top_coef - params.vertical_bot_coef
    np.testing.assert_allclose(tb[:, 4:], 0.0)  # the hitch falls carry no end coefficients of their own

    sling = [0, 1, 2, 3, 0, 3][: model.params.n_sections]  # each section's sling (its group)

    def potential(q: np.ndarray) -> float:
        x_ext = model.extended(q, bnd)
        per_section = q[vb:] @ tb + _slope_stretch_m(model, fr, x_ext)
        delta = np.array([per_section[[i for i, g in enumerate(sling) if g == k]].sum() for k in range(4)])
        return float(0.5 * np.sum(k_ax * delta**2))

    def force(q: np.ndarray) -> np.ndarray:
        out = model.nonlinear_force(fr, model.extended(q, bnd))
        out[vb:] -= np.einsum("i,ai,bi,b->a", k_ax, tb[:, :4], tb[:, :4], q[vb:])  # the linear part is in K
        return out

    rng = np.random.default_rng(3)
    q = np.zeros(model.n_dof)
    q[:vb] = rng.normal(scale=0.05, size=vb)
    q[vb:] = rng.normal(scale=2e-4, size=nv)
    assert model.strains(fr, model.extended(q, bnd))[0].min() > model.strain_floor(fr).max()  # nothing slack
    f = force(q)
    grad = np.zeros(model.n_dof)
    jac = np.zeros((model.n_dof, model.n_dof))
    f_nl = lambda qq: model.nonlinear_force(fr, model.extended(qq, bnd))  # noqa: E731
    for j in range(model.n_dof):
        h = 1e-6 if j < vb else 1e-8
        e = np.zeros(model.n_dof)
        e[j] = h
        grad[j] = (potential(q + e) - potential(q - e)) / (2 * h)
        jac[:, j] = (f_nl(q + e) - f_nl(q - e)) / (2 * h)
    print(f"max |F + grad V| / max |F| = {np.max(np.abs(f + grad)) / np.max(np.abs(f)):.2e}")
    np.testing.assert_allclose(f, -grad, rtol=1e-6, atol=1e-7 * np.max(np.abs(f)))
    J = model.nonlinear_jacobian(fr, model.extended(q, bnd))
    np.testing.assert_allclose(J, jac, rtol=1e-5, atol=1e-6 * np.max(np.abs(J)))


def test_speed_controller_drive(case, seed2):
    """vertical_drive speed_controller: the PI loop on the elastic αR is a damper kp / R and a
    spring ki / R on the sheave periphery (default gains: critically damped at the bandwidth)."""
    free = lift_params_nroping(case, seed2, False, sheave="free")
    ctl = lift_params_nroping(case, seed2, False, sheave="speed_controller", gains=(2.0e3, 3.0e4))
    a = free.vertical_names.index("alpha_r_m")
    r_m = seed2.installation.sheave_radius_m
    dk = ctl.vertical_extra_K - free.vertical_extra_K
    dc = ctl.vertical_extra_C - free.vertical_extra_C
    expect_k, expect_c = np.zeros_like(dk), np.zeros_like(dc)
    expect_k[a, a], expect_c[a, a] = 3.0e4 / r_m, 2.0e3 / r_m
    np.testing.assert_allclose(dk, expect_k, atol=1e-9)
    np.testing.assert_allclose(dc, expect_c, atol=1e-9)
    kp, ki, m_eq = vn.speed_controller_gains(harmonised_vertical(seed2, case), 1.5)
    w = 2 * math.pi * 1.5
    assert (kp, ki) == pytest.approx((2 * w * r_m * m_eq, w * w * r_m * m_eq), rel=1e-12)
    # config keys: bandwidth-tuned by default, explicit gains win
    c = case.with_options(vertical_drive="speed_controller", speed_controller_kp_nm_s_per_m=5.0e3)
    tuned = lift_params_nroping(c, seed2, False)
    assert tuned.vertical_extra_C[a, a] - free.vertical_extra_C[a, a] == pytest.approx(5.0e3 / r_m, rel=1e-12)
    assert tuned.vertical_extra_K[a, a] - free.vertical_extra_K[a, a] == pytest.approx(ki / r_m, rel=1e-12)


def test_nroping_case_builds_2to1_lateral_geometry(tmp_path, case):
    """A case with vertical_model seed001 and a 2:1 vertical config: the sheave falls run at twice
    the car speed, the hitch falls (``lateral_falls: all``, the default) stand still, and every fall
    carries half the 1:1 tension (Table 1, rope tension ratio 1/n, rope weight aside); the rope
    model gets the static tensions (the inertial part is its dynamic tension), the frequency
    estimates the inertial ones."""
    from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip

    c2 = case.with_options(vertical_model="seed001", vertical_config=str(ROOT / "config" / "vertical_2to1.yaml"))
    trip = SCurveTrip.plan(10.0, 200.0, DriveLimits(4.0, 1.0, 1.0), t0_s=0.0)
    model, inputs = build_lift(c2, trip, HarmonicSway(0.0, 0.3, 0.0, 0.25), CubicModeShape(), True)
    _, inputs1 = build_lift(case, trip, HarmonicSway(0.0, 0.3, 0.0, 0.25), CubicModeShape(), True)
    assert model.params.section_names[4:] == ("susp_car_fall2", "susp_cw_fall2")
    assert inputs.static_tension and not inputs1.static_tension
    for t in (3.0, 20.0):  # accelerating, then at rated speed
        fr, fr1 = inputs.frame(t), inputs1.frame(t)
        _, v, a, _ = trip.sample(t)
        np.testing.assert_allclose(fr.w_m_s, [2 * v, v, -v, -2 * v, 0.0, 0.0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(fr.length_m[:4], fr1.length_m, rtol=1e-12)
        np.testing.assert_allclose(fr.length_m[4:], fr1.length_m[[0, 3]], rtol=1e-12)
        np.testing.assert_allclose(fr.length_rate_m_s[:4], fr1.length_rate_m_s, rtol=1e-12)
        inertial = inputs.tensions(t, inertial=True)
        assert 2 * inertial.bottom_n[0] == pytest.approx(fr1.tension_bot_n[0], rel=1e-12)
        np.testing.assert_allclose(inertial.bottom_n[4:], inertial.bottom_n[[0, 3]], rtol=1e-12)
        rope_w = case.installation.suspension.mass_per_length_kg_m * (G + a) * fr.length_m[0]
        assert inertial.top_n[0] - inertial.bottom_n[0] == pytest.approx(rope_w, rel=1e-9)
        static = inputs.tensions(t, inertial=False)
        np.testing.assert_allclose(fr.tension_bot_n, static.bottom_n, rtol=1e-12)
        np.testing.assert_allclose(inertial.top_n[[1, 2]], fr1.tension_top_n[[1, 2]], rtol=1e-12)
    assert abs(trip.sample(3.0)[2]) > 0.5  # the first instant really is accelerating


@pytest.mark.slow
def test_trip_matches_the_standalone_seed001_model(seed2):
    """A 2:1 trip (20 → 60 m at 2 m/s, 1 m/s², 1 m/s³), PI speed loop, no sway: the coupled model
    (elastic DOFs from the static state carried along the profile, rigid-body inertia and ideal
    feed-forward as loads, static rope tensions) against seed 001's own formulation (absolute
    coordinates under gravity, the controller's torque with the same feed-forward and the static
    torque, integrated by LSODA at rtol 1e-9). Compensating ropes made negligible (1e-4 kg/m,
    EA 1 N, 1 kg sheave): the standalone run has none.

    Checked: the elastic deviations of frame, car body, passengers and counterweight from the
    moving static state agree to 1 % of their largest value (measured 0.11–0.13 %: what is left
    is the neglected motion of the static sag along the travel), and the ISO 18738-1 figures of
    the car body's acceleration to 1 % (measured 0.06 %)."""
    import yaml
    from scipy.integrate import solve_ivp

    from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
    from liftsim_ros.physics.ride_quality import ride_quality

    d = yaml.safe_load((ROOT / "config" / "highrise.yaml").read_text())
    d["installation"]["compensating_ropes"].update(
        count=1, mass_per_length_kg_m=1e-4, axial_stiffness_n=1.0, axial_stiffness_of="one_rope"
    )
    d["installation"]["masses"]["comp_sheave_kg"] = 1.0
    base = parse_case(d, "x")
    assert isinstance(base, LiftCase)
    kp, ki = 4.0e4, 2.0e5
    case = base.with_options(
        n_modes=2, nonlinear=False, vertical=True, guides="off", vertical_model="seed001",
        vertical_config=str(ROOT / "config" / "vertical_2to1.yaml"), vertical_drive="speed_controller",
        speed_controller_kp_nm_s_per_m=kp, speed_controller_ki_nm_per_m=ki,
    )  # fmt: skip
    trip = SCurveTrip.plan(20.0, 60.0, DriveLimits(2.0, 1.0, 1.0), t0_s=1.0)
    model, inputs = build_lift(case, trip, HarmonicSway(0.0, 0.3, 0.0, 0.25), CubicModeShape(), True)
    assert inputs.static_tension and inputs.shaft.roping_ratio == 2
    res = simulate(model, inputs, trip.t_end_s + 3.0, out_dt_s=0.002, dt_s=0.002, method="midpoint")
    names, vb = model.params.vertical_names, model.vert_base

    n = seed2.roping.ratio
    vp = harmonised_vertical(seed2, case)  # the case's masses, ropes and shaft (sling lengths n L)
    for y in (20.0, 60.0):
        lengths = inputs.shaft.lengths_m(y)
        assert vn.sling_lengths_m(vp, y) == pytest.approx((n * lengths[0], n * lengths[3]), rel=1e-12)
    r_m, rigid = vp.installation.sheave_radius_m, vn.rigid_travel_mode(vp)

    def feedforward_nm(t: float) -> float:
        y, _, a, _ = trip.sample(t)
        return r_m * float(rigid @ vn.assemble(vp, y).mass_kg @ rigid) / n * a

    ctl = vn.SpeedController(
        position_setpoint_m=lambda t: n * trip.sample(t)[0],
        velocity_setpoint_m_s=lambda t: n * trip.sample(t)[1],
        kp_nm_s_per_m=kp, ki_nm_per_m=ki, feedforward_torque_nm=feedforward_nm,
    )  # fmt: skip
    inp = vn.VerticalInputs(controller=ctl)
    eq0 = vn.static_equilibrium(vp, 20.0).q_m
    sol = solve_ivp(
        lambda t, x: vn.rhs(t, x, inp, vp), (0.0, float(res.t_s[-1])), np.concatenate([eq0, np.zeros_like(eq0)]),
        method="LSODA", t_eval=res.t_s, rtol=1e-9, atol=1e-11, max_step=0.01,
    )  # fmt: skip
    assert sol.success
    snames = vn.dof_names(vp)
    ht = np.array([trip.sample(t)[0] for t in res.t_s])
    static = np.array([vn.static_equilibrium(vp, y).q_m for y in ht])
    for nm in ("y_fr_m", "y_ca_m", "y_pa_m", "y_cw_m"):
        dev = sol.y[snames.index(nm)] - static[:, snames.index(nm)]
        u = res.q[:, vb + names.index(nm)]
        rel = np.max(np.abs(dev - u)) / np.max(np.abs(dev))
        print(f"{nm}: largest elastic deviation {np.max(np.abs(dev)):.4e} m, coupled - standalone {rel:.2e} of it")
        assert np.max(np.abs(dev)) > 1e-3  # the drive really strains the structure
        assert rel < 0.01
    i_ca = snames.index("y_ca_m")
    acc_s = np.array([vn.rhs(float(t), sol.y[:, k], inp, vp)[len(snames) + i_ca] for k, t in enumerate(sol.t)])
    prof = np.array([trip.sample(t) for t in res.t_s])
    acc_c = prof[:, 2] + np.gradient(res.v[:, vb + names.index("y_ca_m")], res.t_s)
    zero = np.zeros_like(ht)
    rq_s = ride_quality(res.t_s, acc_s, zero, zero, prof[:, 1])
    rq_c = ride_quality(res.t_s, acc_c, zero, zero, prof[:, 1])
    for key in ("max_pk_pk_z_m_s2", "a95_pk_pk_z_m_s2", "max_jerk_m_s3", "max_acceleration_m_s2"):
        print(f"{key}: standalone {getattr(rq_s, key):.5f}, coupled {getattr(rq_c, key):.5f}")
        assert getattr(rq_c, key) == pytest.approx(getattr(rq_s, key), rel=0.01)
    assert rq_s.max_pk_pk_z_m_s2 > 0.02  # the drive excites a vibration worth measuring


def _falls_model(case: LiftCase, seed: vn.VerticalParams, falls: bool, guides_on: bool = True):
    shaft = ShaftGeometry(case.installation.geometry, seed.roping.ratio, falls)
    return RopeCarModel(lift_params_nroping(case, seed, guides_on, shaft=shaft)), shaft


def test_falls_leave_the_vertical_structure_unchanged(case, seed2):
    """With the hitch falls as lateral sections the vertical block of M, C and K is the same: the
    sling (its length n L, mass, terminals, pulleys, dashpot) stays on the sheave fall."""
    (m4, s4), (m6, s6) = _falls_model(case, seed2, False), _falls_model(case, seed2, True)
    assert m6.params.section_names[4:] == ("susp_car_fall2", "susp_cw_fall2")
    sway = HarmonicSway(0.0, 0.3, 0.0, 0.25)
    for ht in (0.0, 84.0, 236.0):
        a, _ = m4.matrices(LiftInputs(case, s4, Stationary(ht), sway, CubicModeShape()).frame(0.0))
        b, _ = m6.matrices(LiftInputs(case, s6, Stationary(ht), sway, CubicModeShape()).frame(0.0))
        v4, v6 = m4.vert_base, m6.vert_base
        for x, y in ((a.M, b.M), (a.C, b.C), (a.K, b.K)):
            np.testing.assert_allclose(y[v6:, v6:], x[v4:, v4:], rtol=1e-12)


@pytest.mark.slow
def test_parked_2to1_falls_swing_together_and_add_their_stretching(case, seed2):
    """Car parked at 84 m, a third of the thesis sway, 2:1. Parked, the two falls of a sling have
    the same length, tension, material speed (0) and end motions, so they swing alike (to 1e-9);
    their shared tension then carries the stretching of both, and the car body's 2Ω response is
    larger than with only the sheave falls swinging (measured ×1.74)."""
    c = case.with_options(n_modes=4, nonlinear=True, vertical=True, guides="on")
    sway = HarmonicSway(0.30, 0.30, 0.35 / 3.0, 0.25, ramp_s=10.0)
    amp = {}
    for falls in (False, True):
        model, shaft = _falls_model(c, seed2, falls)
        inputs = LiftInputs(c, shaft, Stationary(84.0), sway, CubicModeShape(), static_tension=True)
        res = simulate(model, inputs, 120.0, out_dt_s=0.05, dt_s=0.02)
        sel = res.t_s >= 40.0
        ca = model.vert_base + model.params.vertical_names.index("y_ca_m")
        amp[falls] = np.ptp(res.q[sel, ca]) / 2
        if falls:
            nm = model.params.n_modes
            for p in range(2):
                base = model.lat_base[p]
                for lead, fall in ((0, 4), (3, 5)):
                    a = res.q[:, base + lead * nm : base + (lead + 1) * nm]
                    b = res.q[:, base + fall * nm : base + (fall + 1) * nm]
                    assert np.max(np.abs(a)) > 0.05
                    np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * np.max(np.abs(a)))
    print(f"2:1 car body 2Ω amplitude: sheave falls only {amp[False]:.3e} m, all falls {amp[True]:.3e} m "
          f"(x{amp[True] / amp[False]:.2f})")
    assert amp[True] > 1.3 * amp[False]
