"""The seed-001 vertical structure carried by the rope model (1:1 or n:1 roping).

:func:`lift_params_nroping` builds :class:`~liftsim_ros.physics.model.ModelParams`
whose vertical block holds the DOFs of
:mod:`liftsim_ros.physics.vertical_nroping` (Alonso & Herrera's model) instead of
the thesis's three masses, and whose four rope sections *are* the rope slings:
the dynamic tension n EA e_i of each section (its axial spring n EA / L_i, the
stretching by the lateral slopes, the slack clip) is the model's own, shared by
the lateral equations and the vertical masses; nothing of the seed-001 slings is
duplicated. Everything else of seed 001 comes in as constant extra matrices.

Vertical DOFs (elastic displacements from the static state, metres, upward;
``VERTICAL_NAMES`` order, the first three keep the thesis model's meaning so
``q[vert_base]`` is still the car (frame) and ``q[vert_base + 2]`` the
counterweight)::

    y_fr_m     car frame (the suspension rope hitch, top of section 1; the
               car-side compensating rope hangs from it)
    y_cs_m     compensating sheave
    y_cw_m     counterweight
    alpha_r_m  αR, traction-sheave periphery; positive hauls the car-side rope
               in (lifts the car), seed 001's convention
    y_ma_m     machine with bedplate on its silent blocks
    y_ca_m     car body on its isolation blocks
    y_pa_m     passengers (only if ``passengers.count > 0``)

Sign conventions of the section ends (derived from the rope's free body at the
sheave; the model's strain is the sling's elongation over its axial length,
the rope-direction displacement of the top end minus that of the bottom end,
both upward):

- section 1 ``susp_car`` (sheave → car): the rope point leaving the sheave on
  the car side moves up with the machine (y_MA) and, when the sheave turns by
  αR in the hauling sense, the rope is pulled over the sheave: the car-side
  rope end at the sheave moves *up* by αR. For 1:1, u_top = +αR + y_MA,
  u_bot = y_FR: e_1 L_1 = αR + y_MA − y_FR, seed 001's car-sling elongation.
  For n:1 the sling has n falls of length L_1 between the machine room
  (sheave, diverters, hitch, all on the machine's bedplate) and the car
  pulleys: its elongation is αR + n y_MA − n y_FR (seed 001's element
  vector), over the rope length n L_1 (``axial_length_ratio`` n).
- section 4 ``susp_cw`` (sheave → counterweight): the same rotation pays rope
  out towards the counterweight: its end at the sheave moves *down* by αR;
  elongation −αR + n y_MA − n y_CW (seed 001's e_c).
  (With the opposite convention for αR, "positive pays out to the car side",
  both signs flip: −αR on section 1, +αR on section 4.)
- sections 2, 3 (compensating ropes): top at the car frame / counterweight,
  bottom at the compensating sheave, exactly as in the thesis model.

Check: the rigid travel (αR, y_FR, y_CA, y_PA, y_CW) = (n, 1, 1, 1, −1)
strains neither suspension sling; the tension then pulls the frame up
(n times the rope tension: n falls) and the sheave rim down on the car side,
as a free body of sheave and car requires.

Reference state: the vertical DOFs are measured from the static equilibrium
carried rigidly along the kinematic profile (rigid travel r per metre of car
travel: αR = n, frame, car body, passengers 1, counterweight −1), not from
the quasi-static state of the thesis model. The rigid-body inertia −(M r) a(t)
therefore loads every vertical DOF, the drive's ideal feed-forward
(rᵀ M r / n) a(t) acts on αR (rigid travel is balanced, so only the elastic
response remains), and the rope model's tensions are the static ones
(``LiftInputs.static_tension``): the inertial part of each rope's tension is
its dynamic n EA e. This is what makes the drive's jerk excite the rope
bounce, the car body on its isolation blocks and the passengers, as in seed
001's own formulation (``test/test_coupled_vertical.py`` checks a trip of the
coupled model against the standalone one). Lateral cost of the choice: the
rope's own inertia m a (L − x) is then carried as a uniform dynamic tension
rather than its gradient along the rope.

Modelling choices (stated, not hidden):

- Compensation: the rope model keeps the thesis's two compensating sections
  with their own strains (the rope does not slip round the compensating
  sheave), with the case's compensating ropes and comp-sheave mass; seed 001's
  frictionless loop element (one uniform tension round the sheave) is *not*
  used. Its ``compensation`` block is ignored (the coupled tests compare against
  seed 001 without compensation plus the thesis's two compensating springs).
- Masses are the case's (they set the quasi-static tensions): the
  counterweight is ``counterweight_kg``; ``car_kg`` (with load) is split into
  passengers (seed 001's n_P m_1p), frame and car body in seed 001's
  m_FR : m_CA ratio. The suspension ropes (count, EA, mass per length) are the
  case's, and so are the sling lengths n L_1(t), n L_4(t): seed 001's travel,
  s0f and s0c are replaced by the case shaft's (travel h, s0f = n (h0 − h),
  s0c = n (h0 − b2 − h − c0)).
- n:1: the lateral sections 1 and 4 are the falls over the traction sheave
  (rope speed n v, :class:`~liftsim_ros.physics.geometry.ShaftGeometry`). With a
  shaft built with ``falls=True`` (``scenario.model.lateral_falls: all``, the
  default) the other n − 1 falls per side are lateral sections too, in one
  ``strain_group`` with their sheave fall: they add their slope stretching to
  the sling's elongation and feel its tension; the sling's vertical elements
  (elongation, length n L, lumped mass, series springs, dashpot) stay on the
  sheave fall. Without, they stretch with the sling but do not swing. The
  compensating ropes hang 1:1.
- End terminals (one per rope per sling, seed 001's k_end) and the diverter
  pulleys (axle stiffness with wrap angle) are springs in series with the
  sling's ropes without mass between them, so they enter the sling's axial
  stiffness k = 1 / (n L / (n_R EA) + 1 / (n_R k_end) + Σ 1/k_d)
  (``axial_series_stiffness_n_m``), the rope-direction stiffness of seed 001;
  the pulley inertias I_d / r_d² are in M(1,1).
- Rope mass: seed 001 lumps half of each sling on each end; with
  ``lump_rope_mass`` (default) the model lumps half of every section's rope
  mass n m L_i(t) on each of its ends through the end coefficients (at the
  current lengths), for the compensating sections too. Off, the vertical
  masses are the rigid bodies only (the thesis's "longitudinal rope inertia
  neglected").
- Damping: seed 001's element dampers. The non-rope elements (silent blocks
  c_MA, isolation blocks n_ib c_ib, passengers, brake c_BR) are in the
  constant extra C; each rope section has a dashpot on its axial spring,
  c_i = 2 ζ_i sqrt(n EA / L_i · m_i): the slings with seed 001's single-rope
  factor ς and the suspended mass (m_FR + m_CA + m_PA, resp. m_CW), exactly
  seed 001's c_f, c_c for n = 1; the compensating sections with the case's
  ``vertical_damping_ratio`` on the comp-sheave mass. The thesis model's modal
  ζ_long is not used here (it would damp the isolation-block and passenger
  modes twice); ``damping="modal"`` uses it instead of every element damper
  (ζ_long on every mode of the coupled vertical system, from the generalised
  eigenproblem with the full mass matrix).
- Drive: ``sheave="held"`` (default) puts seed 001's brake element k_BR, c_BR
  on αR: the brake, or a stiff speed loop holding the sheave to the profile
  (seed 001's ``modal_analysis(sheave="held")``). ``"free"`` leaves αR to the
  ropes and the sheave inertia (a drive with no position feedback).
  ``"speed_controller"``: seed 001's PI speed loop on the sheave periphery,
  T = T_ff + kp (v_ref − α̇R) + ki (s_ref − αR). The rope model's DOFs are
  elastic displacements from the kinematic profile, so with the setpoints
  being that profile (n × the car's) and T_ff the static plus inertial torque
  of the rigid travel, the loop acts on the elastic αR alone: a damper kp / R
  and a spring ki / R on αR (force = torque / R). Gains are configurable;
  by default they are tuned like ``liftsim simulate``'s vertical runs
  (:func:`~liftsim_ros.physics.vertical_nroping.speed_controller_gains`). A
  free drive-torque input is the standalone model's (``VerticalInputs``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics import roping
from liftsim_ros.physics import vertical_nroping as vn
from liftsim_ros.physics.builders import lift_params
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.geometry import ShaftGeometry
from liftsim_ros.physics.model import Array, ModelParams

VERTICAL_NAMES: tuple[str, ...] = ("y_fr_m", "y_cs_m", "y_cw_m", "alpha_r_m", "y_ma_m", "y_ca_m", "y_pa_m")
_SEED_INDEX = {name: i for i, name in enumerate(vn.DOF_NAMES)}


def harmonised_vertical(vertical: vn.VerticalParams, case: LiftCase) -> vn.VerticalParams:
    """Seed-001 parameters made consistent with the rope model's case (see the module notes)."""
    r = vertical.roping
    inst = case.installation
    m_pa = vertical.passengers.mass_kg
    body = inst.car_kg - m_pa
    if body <= 0.0:
        raise ConfigError(
            "vertical_model.passengers", m_pa, f"passenger mass must be < the case's car_kg {inst.car_kg}"
        )
    ms = vertical.masses
    share = ms.frame_kg / (ms.frame_kg + ms.car_kg)
    masses = dataclasses.replace(
        ms, frame_kg=body * share, car_kg=body * (1.0 - share), counterweight_kg=inst.counterweight_kg
    )
    geo, n = inst.geometry, r.ratio
    installation = dataclasses.replace(
        vertical.installation,
        travel_m=geo.travel_m,
        s0_car_m=n * (geo.sheave_height_m - geo.travel_m),
        s0_cw_m=n * (geo.sheave_height_m - geo.diverter_drop_m - geo.travel_m - geo.cw_offset_m),
    )
    susp = inst.suspension
    roping = dataclasses.replace(
        r,
        n_ropes=susp.count,
        rope_ea_n=susp.axial_stiffness_one_rope_n,
        rope_mass_per_length_kg_m=susp.mass_per_length_kg_m,
    )
    return dataclasses.replace(vertical, roping=roping, masses=masses, installation=installation, compensation=None)


def vertical_names(vertical: vn.VerticalParams) -> tuple[str, ...]:
    """The coupled model's vertical DOF names (passengers only if there are any)."""
    return VERTICAL_NAMES if vertical.passengers.count > 0 else VERTICAL_NAMES[:-1]


def non_rope_matrices(
    vertical: vn.VerticalParams, names: tuple[str, ...], brake: bool, safety_gear: bool = False
) -> tuple[Array, Array, Array]:
    """Seed 001's M, C, K without the rope slings (and their masses), on ``names`` order.

    From :func:`vertical_nroping.assemble` with the sling rope mass and sling
    damping set to zero; the sling springs (reported by ``assemble``) are
    subtracted element by element.
    """
    bare = dataclasses.replace(
        vertical, roping=dataclasses.replace(vertical.roping, rope_mass_per_length_kg_m=0.0, rope_damping_ratio=0.0)
    )
    sys = vn.assemble(bare, 0.0, brake_engaged=brake, emergency_engaged=safety_gear)
    seed_names = sys.dof_names
    n = vertical.roping.ratio
    k = np.array(sys.stiffness_n_m)
    col = {nm: i for i, nm in enumerate(seed_names)}
    b_f = np.zeros(len(seed_names))
    b_f[col["alpha_r_m"]] += 1.0
    b_f[col["y_ma_m"]] += n
    b_f[col["y_fr_m"]] -= n
    b_c = np.zeros(len(seed_names))
    b_c[col["alpha_r_m"]] -= 1.0
    b_c[col["y_ma_m"]] += n
    b_c[col["y_cw_m"]] -= n
    k -= sys.car_sling_stiffness_n_m * np.outer(b_f, b_f) + sys.cw_sling_stiffness_n_m * np.outer(b_c, b_c)
    n = len(names)
    out = [np.zeros((n, n)) for _ in range(3)]
    idx = [(a, col[nm]) for a, nm in enumerate(names) if nm in col]
    for src, dst in zip((sys.mass_kg, sys.damping_n_s_m, k), out, strict=True):
        for a, sa in idx:
            for b, sb in idx:
                dst[a, b] = src[sa, sb]
    # the sling springs cancel to round-off; clean the exact zeros back
    kk = out[2]
    kk[np.abs(kk) < 1e-9 * np.max(np.abs(kk))] = 0.0
    return out[0], out[1], kk


def series_stiffness(vertical: vn.VerticalParams) -> tuple[float, float]:
    """Rope-direction stiffness (N/m) in series with the car-side and cw-side slings' ropes:
    one end terminal per rope and the side's diverter pulleys (``inf`` if all rigid)."""
    r = vertical.roping
    out = []
    for side, k_end in (("car", r.end_stiffness_car_n_m), ("cw", r.end_stiffness_cw_n_m)):
        ends = math.inf if math.isinf(k_end) else r.n_ropes * k_end
        pulleys = [p.stiffness_n_m for p in r.diverter_pulleys if p.side == side]
        out.append(roping.series_stiffness_n_m([ends, *pulleys]))
    return out[0], out[1]


Drive = Literal["held", "free", "speed_controller"]


def lift_params_nroping(
    case: LiftCase,
    vertical: vn.VerticalParams,
    guides_on: bool,
    *,
    sheave: Drive | None = None,
    lump_rope_mass: bool = True,
    damping: Literal["elements", "modal"] = "elements",
    gains: tuple[float, float] | None = None,
    shaft: ShaftGeometry | None = None,
    safety_gear: bool | None = None,
) -> ModelParams:
    """Model constants of the 1:1 or n:1 lift with seed 001's vertical structure (module notes).

    ``sheave``: default the case's ``scenario.model.vertical_drive``. ``gains``
    ``(kp [N m s/m], ki [N m/m])`` of the speed controller: default the case's
    ``speed_controller_*`` keys, else tuned to ``speed_controller_bandwidth_hz``.
    ``damping="modal"`` replaces every vertical damper by the thesis's modal
    damping, ratio ``vertical_damping_ratio`` on every mode of the coupled
    vertical mass–spring system (cheaper to integrate: proportional damping).
    ``safety_gear``: seed 001's buffer / safety-gear element k_EM, c_EM between the
    car frame and its position on the profile (default the case's
    ``vertical_safety_gear``; meant for a parked car: it holds the frame where
    the profile has it). ``shaft``: the lateral sections (default the four, the sheave falls); one
    built with ``falls=True`` adds the other falls of each sling, which share
    its tension (``strain_group``) and carry no vertical coefficients of their
    own (the sling's elongation, length n L, mass and series elements stay
    on its sheave fall).
    """
    opts = case.scenario.model
    sheave = sheave if sheave is not None else opts.vertical_drive  # type: ignore[assignment]
    if sheave not in ("held", "free", "speed_controller"):
        raise ConfigError("sheave", sheave, "must be 'held', 'free' or 'speed_controller'")
    if damping not in ("elements", "modal"):
        raise ConfigError("damping", damping, "must be 'elements' or 'modal'")
    vp = harmonised_vertical(vertical, case)
    if shaft is not None and shaft.roping_ratio != vp.roping.ratio:
        raise ConfigError("shaft.roping_ratio", shaft.roping_ratio, f"must equal roping.ratio {vp.roping.ratio}")
    base = lift_params(case, guides_on, shaft)
    names = vertical_names(vp)
    n_vert, n_sec = len(names), base.n_sections
    safety_gear = opts.vertical_safety_gear if safety_gear is None else safety_gear
    m, c, k = non_rope_matrices(vp, names, brake=sheave == "held", safety_gear=safety_gear)
    inst = case.installation
    d = {nm: i for i, nm in enumerate(names)}
    n = vp.roping.ratio
    if sheave == "speed_controller":
        if gains is None:
            kp, ki = opts.speed_controller_kp_nm_s_per_m, opts.speed_controller_ki_nm_per_m
            if kp is None or ki is None:
                tuned = vn.speed_controller_gains(vp, opts.speed_controller_bandwidth_hz)
                kp = tuned[0] if kp is None else kp
                ki = tuned[1] if ki is None else ki
            gains = (kp, ki)
        r_m = vp.installation.sheave_radius_m
        a = d["alpha_r_m"]
        c[a, a] += gains[0] / r_m
        k[a, a] += gains[1] / r_m
    mass = np.diag(m).copy()
    mass[d["y_cs_m"]] += inst.comp_sheave_kg
    extra_m = m - np.diag(np.diag(m))
    top = np.zeros((n_vert, n_sec))
    bot = np.zeros((n_vert, n_sec))
    # section 1 susp_car: top = +αR + n y_MA (sheave rim, hitch and diverters), bottom = n y_FR (car pulleys)
    top[d["alpha_r_m"], 0], top[d["y_ma_m"], 0] = 1.0, n
    bot[d["y_fr_m"], 0] = n
    # sections 2, 3 comp_car / comp_cw: frame / counterweight -> compensating sheave
    top[d["y_fr_m"], 1], bot[d["y_cs_m"], 1] = 1.0, 1.0
    top[d["y_cw_m"], 2], bot[d["y_cs_m"], 2] = 1.0, 1.0
    # section 4 susp_cw: top = −αR + n y_MA (sheave rim, counterweight side), bottom = n y_CW
    top[d["alpha_r_m"], 3], top[d["y_ma_m"], 3] = -1.0, n
    bot[d["y_cw_m"], 3] = n
    ms = vp.masses
    suspended = ms.frame_kg + ms.car_kg + vp.passengers.mass_kg
    zeta_s, zeta_c = vp.roping.rope_damping_ratio, inst.vertical_damping_ratio
    # seed 001's c_f = 2 ς sqrt(k_f m / n²) on the rope-direction element
    extra = n_sec - 4  # the other falls: no vertical elements of their own
    sec_damp = np.array(
        [
            [zeta_s, zeta_c, zeta_c, zeta_s] + [0.0] * extra,
            [suspended / n**2, inst.comp_sheave_kg, inst.comp_sheave_kg, ms.counterweight_kg / n**2] + [0.0] * extra,
        ]
    )
    k_car, k_cw = series_stiffness(vp)
    rigid = dict(zip(vn.dof_names(vp), vn.rigid_travel_mode(vp), strict=True))
    r = np.array([rigid.get(nm, 0.0) for nm in names])
    return dataclasses.replace(
        base,
        vertical_names=names,
        vertical_mass_kg=mass,
        vertical_top=np.full(n_sec, -1, dtype=np.int64),
        vertical_bot=np.full(n_sec, -1, dtype=np.int64),
        vertical_top_coef=top,
        vertical_bot_coef=bot,
        vertical_extra_M=extra_m,
        vertical_extra_C=c if damping == "elements" else None,
        vertical_extra_K=k,
        vertical_lump_rope_mass=lump_rope_mass,
        vertical_section_damping=sec_damp if damping == "elements" else None,
        vertical_rigid_mode=r,
        vertical_feedforward_dof=d["alpha_r_m"],
        axial_length_ratio=np.array([n, 1.0, 1.0, n] + [1.0] * extra, dtype=float),
        axial_series_stiffness_n_m=np.array([k_car, math.inf, math.inf, k_cw] + [math.inf] * extra),
    )
