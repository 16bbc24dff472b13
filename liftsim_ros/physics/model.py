"""Assembly of the nonstationary rope–car model in mass-matrix form.

State and equations
-------------------
Generalised coordinates ``q`` (shape ``(n_dof,)``), laid out as

    for plane in (in-plane V, out-of-plane W):
        for section i: N sine-mode amplitudes a_1..a_N of section i
        lateral junction DOFs of that plane (the car on its guides, the rig mass)
    vertical DOFs (elastic displacements, upward: car, comp. sheave, counterweight)

and the equations of motion

    M(t) q̈ + C(t) q̇ + K(t) q = F(t) + f_nl(t, q)

Each section's lateral equations are the Galerkin projection (module
:mod:`liftsim_ros.physics.galerkin`) of the moving-string equation

    m (V_tt + 2 w V_zt + w² V_zz + ẇ V_z) − ∂z(T V_z) + c (V_t + w V_z) = 0

written on s = (z_top − z)/L(t). With U(s, t) = V(z, t) the material derivative
is U_t + c U_s with the convective speed ``c(s) = (ż_top − w − s L̇)/L``: its
two parts c0 = (ż_top − w)/L and c1 = −L̇/L carry every moving-basis term (L̇,
L̈) as well as the Coriolis (2 c U_st), centrifugal (c² U_ss) and
ẇ terms ((c_t + c c_s) U_s). Nothing of order ε = v/(ω0 L0) is dropped.

The projection is the weak form: the tension term is integrated by parts, so
a lateral junction (the car between sections 1 and 2) gets the projections of
both ropes onto their end interpolants, which equal the rope end forces; no
end slopes are evaluated. Every rope equation is multiplied by its number of
ropes, which keeps M and K symmetric in the stationary case.

Prescribed end motions (building sway at the sheave, diverter pulley, car and
counterweight heights; zero at the pit) enter F through the boundary columns
of the section matrices (their displacement, velocity and acceleration).

Nonlinear stretching (docs/model.md §6): the dynamic strain of section i is
uniform along it,

    e_i = (u_top − u_bot)/L_i + 1/(2 L_i²) Σ_planes ∫_0^1 U_s² ds,

(U including the chord), and adds n EA e_i to the tension: in the lateral
equations this is f_nl = −(n EA e_i / L_i) A0 a (quadratic through u × a,
cubic through a³: parametric and autoparametric excitation, in/out-of-plane
coupling and whirling); on the vertical masses the linear part is the
stiffness n EA / L_i and the slope part is the forcing at twice the sway
frequency. The potential energy Σ n EA L e²/2 generates both, so the coupling
is conservative.

Generalised vertical structure (optional, :mod:`.coupled_vertical`): each
section end's elastic displacement may be any combination of vertical DOFs
(``vertical_top_coef`` / ``vertical_bot_coef``, shape (n_vert, n_sections);
e.g. the suspension ropes' top ends move with the traction-sheave periphery
and the machine), so that e_i = (t_iᵀ u − b_iᵀ u)/L_i + slope part and the
section's axial spring is k_i (b_i − t_i)(b_i − t_i)ᵀ, k_i = n EA / L_i; constant
non-rope elements come in as ``vertical_extra_M/C/K``; optionally half of each
section's rope mass n m L_i(t) is lumped on each end (½ (t tᵀ + b bᵀ)), and
the rope sections get element dashpots 2 ζ_i sqrt(n EA/L_i m_i) instead of
modal damping. Unused (the default), the integer incidences ``vertical_top``
/ ``vertical_bot`` and diagonal masses give exactly the thesis model.

n:1 slings (``axial_length_ratio`` r_i, ``axial_series_stiffness_n_m``):
longitudinal rope inertia neglected and the pulleys turning freely, the
tension is uniform over all r_i falls of a sling, so the stretching rope is
r_i L_i long and its axial stiffness is k_i = n EA / (r_i L_i) in series with
the end terminals and pulley axles. The end coefficients are then the
rope-direction displacements of the sling's ends (e.g. αR + n y_MA at the
sheave, n y_FR at the car pulleys) and the dynamic tension is
k_i (δ_u + S_i) with S_i = ½ ∫ (V_z² + W_z²) dz of the section's own fall:
the strain reported is that tension over n EA. A 1:1 rigid-ended section
has k_i = n EA / L_i and is unchanged.

Strain groups (``strain_group``): sections that are falls of one sling share
its tension k δ, δ = the lead section's elongation + Σ S_i over the group, so
the potential is Σ_groups k δ²/2 and the Jacobian is built on ∇δ of the group.

Reference state (``vertical_rigid_mode`` r): the vertical DOFs may be measured
from the static state carried rigidly along the profile; then −(M r) a_car(t)
loads them, the drive's ideal feed-forward balances the rigid travel on one
DOF, and the inputs give static tensions (the inertial part is n EA e).

Damping (modelling choices): rope lateral damping is modal on the sine modes,
2 ζ ω_n (m L / 2) with ω_n the instantaneous taut-string frequency of mode n
at the section's mean tension; vertical damping is modal (ratio ζ_long on
every mode of the vertical mass–spring system at the current lengths);
guides have a dashpot 2 ζ_g sqrt(k M1) to the building.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Protocol

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from liftsim_ros.physics.damping import FundamentalRatio, damping_per_mode
from liftsim_ros.physics.galerkin import BasisIntegrals, basis_integrals, shape_matrix
from liftsim_ros.physics.sway import ModeShape

Array = NDArray[np.float64]

PLANES: tuple[str, ...] = ("in_plane", "out_of_plane")
END_BUILDING, END_GROUND, END_DOF = 0, 1, 2
# the vertical modal damping is recomputed when any section length has moved by this fraction since the last
# computation: the rope stiffnesses go as 1/L and the modal frequencies at most as L^-1/2, so the damping matrix
# is then off by at most about half of it (0.25 %; test_kernel checks the bound)
CV_REFRESH_REL_LENGTH = 5e-3


class MSlot(IntEnum):
    """Mass pattern slot of each section: coefficient n m L times the Galerkin mass P0."""

    INERTIA = 0


class CSlot(IntEnum):
    """Damping / gyroscopic pattern slots of each section (coefficient in :meth:`RopeCarModel.coefficients`)."""

    CORIOLIS_C0 = 0  # 2 n m L c0 · D0
    CORIOLIS_C1 = 1  # 2 n m L c1 · D1
    DAMPING_IN_PLANE = 2  # modal rope damping on the sine modes, in-plane
    DAMPING_OUT_OF_PLANE = 3  # the same, out-of-plane


class KSlot(IntEnum):
    """Stiffness pattern slots of each section (coefficient in :meth:`RopeCarModel.coefficients`)."""

    CENTRIFUGAL_C0C0 = 0  # n m L c0² · S0
    CENTRIFUGAL_C0C1 = 1  # 2 n m L c0 c1 · S1
    CENTRIFUGAL_C1C1 = 2  # n m L c1² · S2
    CONVECTIVE_D0 = 3  # n m L (ċ0 + c0 c1) · D0
    CONVECTIVE_D1 = 4  # n m L (ċ1 + c1²) · D1
    TENSION_TOP = 5  # n T_top / L · A0 (uniform tension)
    TENSION_GRADIENT = 6  # n (T_bot − T_top) / L · A1 (tension growing along s)


@dataclass(frozen=True)
class Junction:
    """A point mass carrying the end(s) of rope sections laterally, in one plane.

    ``ends`` lists (section, end) with end 0 = top, 1 = bottom. The mass is tied
    to the building (``to_building=True``, the car's guides) or to the ground
    (the rig frame) by a spring ``stiffness_n_m`` and a dashpot ``damping_n_s_m``.
    """

    name: str
    mass_kg: float
    stiffness_n_m: float
    damping_n_s_m: float
    ends: tuple[tuple[int, int], ...]
    to_building: bool


@dataclass(frozen=True)
class ModelParams:
    """Everything constant about one model (frozen; build with a builder in :mod:`.builders`).

    Per-section arrays have shape ``(n_sections,)``; ``end_kind[p, i, e]`` is
    END_BUILDING, END_GROUND or END_DOF for plane p, section i, end e (0 top, 1 bottom).
    """

    n_modes: int
    section_names: tuple[str, ...]
    n_ropes: Array
    mass_per_length_kg_m: Array
    ea_one_rope_n: Array
    lateral_damping_ratio: Array  # shape (2, n_sections): plane, section
    end_kind: NDArray[np.int64]  # shape (2, n_sections, 2)
    junctions: tuple[tuple[Junction, ...], tuple[Junction, ...]]  # per plane
    vertical_names: tuple[str, ...]
    vertical_mass_kg: Array
    vertical_top: NDArray[np.int64]  # vertical DOF at each section's top end, -1 if fixed
    vertical_bot: NDArray[np.int64]
    vertical_damping_ratio: float
    nonlinear: bool = True
    vertical: bool = True
    building_height_m: float = 1.0
    slack_clip: bool = True  # ropes cannot push: hold the strain at the slack floor (else SlackRopeError)
    # --- optional generalised vertical structure (None / False: the integer incidences above, diagonal masses)
    # coefficient of each vertical DOF in the elastic displacement of each section's top / bottom end,
    # shape (n_vert, n_sections); when given they replace vertical_top / vertical_bot
    vertical_top_coef: Array | None = None
    vertical_bot_coef: Array | None = None
    # constant non-rope vertical elements (mounts, isolation blocks, passengers, sheave inertia, brake),
    # shape (n_vert, n_vert), added to the vertical block of M, C, K
    vertical_extra_M: Array | None = None
    vertical_extra_C: Array | None = None
    vertical_extra_K: Array | None = None
    # half of each section's rope mass n m L(t) lumped on each of its ends (through the end coefficients)
    vertical_lump_rope_mass: bool = False
    # element dashpots on the rope sections' axial springs instead of modal damping: shape (2, n_sections),
    # row 0 the ratio ζ_i, row 1 a reference mass m_i: c_i = 2 ζ_i sqrt(k_i · m_i), k_i the axial stiffness
    vertical_section_damping: Array | None = None
    # n:1 slings: the rope of section i that stretches is r_i L_i long (all r_i falls of the sling, shape
    # (n_sections,), default 1); the end coefficients are then rope-direction displacements of the sling's
    # ends and the lumped rope masses use coefficient / r_i (the falls' ends move 1/r_i as fast as the rope)
    axial_length_ratio: Array | None = None
    # stiffness in series with each section's ropes (terminals, pulley axles; all ropes together, rope
    # direction, N/m, shape (n_sections,), inf = rigid, the default)
    axial_series_stiffness_n_m: Array | None = None
    # vertical DOFs measured from the static state carried rigidly along the profile (instead of the
    # quasi-static one): r, shape (n_vert,), is each DOF's displacement per metre of car travel; the rigid
    # body inertia −(M r) a_car(t) then loads the vertical DOFs, and the drive's ideal feed-forward
    # (rᵀ M r / r_d) a_car(t) acts on DOF d = ``vertical_feedforward_dof`` (the sheave periphery); the
    # inputs must then give the static tensions (``LiftInputs.static_tension``), the inertial part of the
    # rope tension being the dynamic n EA e
    vertical_rigid_mode: Array | None = None
    vertical_feedforward_dof: int = -1
    # sections that share one tension (the falls of an n:1 sling over free pulleys), shape (n_sections,):
    # equal ids form a group; its first section (the lead) carries the sling's end coefficients, axial
    # length and series stiffness, the others only add their slope stretching and feel the tension
    strain_group: NDArray[np.int64] | None = None
    # optional viscous rope damping on the absolute lateral velocity V_t|z (building-fixed frame, chord
    # included), N·s/m per metre of one rope, shape (n_sections,); None: only the modal damping
    # (docs/model.md §10). Projected: c n L (P0 q̇ + (ż_top/L) D0 q − (L̇/L) D1 q) on every section's basis
    lateral_viscous_damping_n_s_m2: Array | None = None

    @property
    def n_sections(self) -> int:
        return len(self.section_names)


@dataclass
class InputFrame:
    """Everything time-dependent that the model needs at one instant.

    ``length_m`` etc. are the section motions (see
    :class:`liftsim_ros.physics.geometry.SectionMotion`); ``tension_top_n`` and
    ``tension_bot_n`` the quasi-static per-rope tensions; ``end_xi`` the
    building displacement at every rope end, shape ``(2, n_sections, 2, 3)``
    (plane, section, end, [ξ, ξ̇, ξ̈]), used where the end is prescribed or a
    junction's base.
    """

    t_s: float
    length_m: Array
    length_rate_m_s: Array
    length_acc_m_s2: Array
    z_top_m: Array
    z_top_rate_m_s: Array
    z_top_acc_m_s2: Array
    w_m_s: Array
    w_rate_m_s2: Array
    tension_top_n: Array
    tension_bot_n: Array
    end_xi: Array
    car: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    sway: Array = field(default_factory=lambda: np.zeros((2, 3)))


class Inputs(Protocol):
    """The model's time-dependent inputs: kinematics, tensions and building motion."""

    def frame(self, t_s: float) -> InputFrame: ...


@dataclass
class Matrices:
    """M, C, K over the DOFs and the forcing F at one instant (shapes ``(n, n)``, ``(n,)``)."""

    M: Array
    C: Array
    K: Array
    F: Array


class RopeCarModel:
    """The assembled model: constant pattern matrices, per-instant assembly, nonlinear forces.

    All time-dependent coefficients are scalars (per section) multiplying
    constant ``(n_dof, n_ext)`` pattern matrices, so assembling M, C, K at an
    instant is three matrix–vector products (coefficients as data).
    """

    def __init__(self, params: ModelParams):
        self.params = params
        self.basis: BasisIntegrals = basis_integrals(params.n_modes)
        self._f1_ratio = FundamentalRatio(params.n_modes)  # rope damping referred to each section's mode 1
        self._layout()
        self._pattern_matrices()
        self._junction_constants()
        self._axial_slings()
        self._strain_groups()
        self._vertical_structure()
        self._stretching_scatter()
        self._cv_lengths: Array | None = None
        self._cv: Array = np.zeros((self.n_vert, self.n_vert))
        self._n_rhs = 0

    # ---- construction phases (in order; each reads only what the ones before set) -------------
    def _layout(self) -> None:
        """DOF layout and the extended index ``ext[plane, section, coefficient]`` (DOF or n_dof + slot)."""
        p = self.params
        n_sec, nm = p.n_sections, p.n_modes
        self.n_junctions = tuple(len(j) for j in p.junctions)
        lat = [n_sec * nm + nj for nj in self.n_junctions]
        self.lat_base = (0, lat[0])
        self.vert_base = lat[0] + lat[1]
        self.n_vert = len(p.vertical_names) if p.vertical else 0
        self.n_dof = self.vert_base + self.n_vert
        ext = np.full((2, n_sec, nm + 2), -1, dtype=np.int64)
        slots: list[tuple[int, int, int]] = []
        for pl in range(2):
            base = self.lat_base[pl]
            for i in range(n_sec):
                ext[pl, i, 1:-1] = base + i * nm + np.arange(nm)
            for j, junc in enumerate(p.junctions[pl]):
                for i, e in junc.ends:
                    if p.end_kind[pl, i, e] != END_DOF:
                        raise ValueError(f"junction {junc.name}: end ({i},{e}) of plane {pl} is not END_DOF")
                    ext[pl, i, 0 if e == 0 else -1] = base + n_sec * nm + j
            for i in range(n_sec):
                for e in (0, 1):
                    col = 0 if e == 0 else nm + 1
                    if p.end_kind[pl, i, e] != END_DOF:
                        ext[pl, i, col] = self.n_dof + len(slots)
                        slots.append((pl, i, e))
                    elif ext[pl, i, col] < 0:
                        raise ValueError(f"end ({i},{e}) of plane {pl} is END_DOF but no junction holds it")
        self.ext = ext
        self.slots = slots
        self.n_ext = self.n_dof + len(slots)
        self._slot_pl = np.array([s[0] for s in slots], dtype=np.int64)
        self._slot_sec = np.array([s[1] for s in slots], dtype=np.int64)
        self._slot_end = np.array([s[2] for s in slots], dtype=np.int64)
        self._slot_ground = np.array([p.end_kind[s] == END_GROUND for s in slots], dtype=bool)

    def _scatter(self, mat: Array, sec: int, planes: tuple[int, ...] = (0, 1)) -> Array:
        """A section matrix ``(N + 2, N + 2)`` placed on its DOF rows and extended columns, ``(n_dof, n_ext)``."""
        out = np.zeros((self.n_dof, self.n_ext))
        for pl in planes:
            idx = self.ext[pl, sec]
            rows = idx < self.n_dof
            out[np.ix_(idx[rows], idx)] += mat[rows]
        return out

    def _pattern_matrices(self) -> None:
        """The constant patterns: ``pattern_M/C/K[section, slot]`` of shape ``(n_dof · n_ext,)``.

        M, C, K at an instant are Σ coefficient[section, slot] · pattern[section, slot] (slots:
        :data:`M_SLOTS`, :data:`C_SLOTS`, :data:`K_SLOTS`, coefficients from :meth:`coefficients`).
        """
        b = self.basis
        nm = self.params.n_modes
        mode_diag = np.zeros((nm + 2, nm + 2))
        mode_diag[1:-1, 1:-1] = np.diag(np.arange(1, nm + 1, dtype=float))
        m_mats: dict[int, tuple[Array, tuple[int, ...]]] = {MSlot.INERTIA: (b.P0, (0, 1))}
        c_mats: dict[int, tuple[Array, tuple[int, ...]]] = {
            CSlot.CORIOLIS_C0: (b.D0, (0, 1)),
            CSlot.CORIOLIS_C1: (b.D1, (0, 1)),
            CSlot.DAMPING_IN_PLANE: (mode_diag, (0,)),
            CSlot.DAMPING_OUT_OF_PLANE: (mode_diag, (1,)),
        }
        k_mats: dict[int, tuple[Array, tuple[int, ...]]] = {
            KSlot.CENTRIFUGAL_C0C0: (b.S0, (0, 1)),
            KSlot.CENTRIFUGAL_C0C1: (b.S1, (0, 1)),
            KSlot.CENTRIFUGAL_C1C1: (b.S2, (0, 1)),
            KSlot.CONVECTIVE_D0: (b.D0, (0, 1)),
            KSlot.CONVECTIVE_D1: (b.D1, (0, 1)),
            KSlot.TENSION_TOP: (b.A0, (0, 1)),
            KSlot.TENSION_GRADIENT: (b.A1, (0, 1)),
        }

        def patterns(mats: dict[int, tuple[Array, tuple[int, ...]]], n_slots: int) -> Array:
            out = np.zeros((self.params.n_sections, n_slots, self.n_dof * self.n_ext))
            for i in range(self.params.n_sections):
                for slot, (mat, planes) in mats.items():
                    out[i, slot] = self._scatter(mat, i, planes).reshape(-1)
            return out

        self.pattern_M = patterns(m_mats, len(MSlot))
        self.pattern_C = patterns(c_mats, len(CSlot))
        self.pattern_K = patterns(k_mats, len(KSlot))
        # flat (section-major, slot-minor) views for the coefficient products
        self._GM = self.pattern_M.reshape(-1, self.n_dof * self.n_ext)
        self._GC = self.pattern_C.reshape(-1, self.n_dof * self.n_ext)
        self._GK = self.pattern_K.reshape(-1, self.n_dof * self.n_ext)
        # the uniform-tension (A0) pattern of each section, for the stretching Jacobian
        self._GA0 = self.pattern_K[:, KSlot.TENSION_TOP]

    def _junction_constants(self) -> None:
        """Constant M, C, K parts: junction masses, guide springs and dashpots."""
        p = self.params
        n_sec, nm = p.n_sections, p.n_modes
        self._M0 = np.zeros((self.n_dof, self.n_dof))
        self._C0 = np.zeros((self.n_dof, self.n_dof))
        self._K0 = np.zeros((self.n_dof, self.n_dof))
        self._junc_idx: list[tuple[int, int, Junction, int, int]] = []  # (plane, dof, junc, sec, end)
        for pl in range(2):
            for j, junc in enumerate(p.junctions[pl]):
                d = self.lat_base[pl] + n_sec * nm + j
                self._M0[d, d] += junc.mass_kg
                self._C0[d, d] += junc.damping_n_s_m
                self._K0[d, d] += junc.stiffness_n_m
                i, e = junc.ends[0]
                self._junc_idx.append((pl, d, junc, i, e))

    def _axial_slings(self) -> None:
        """n:1 sling length ratios and series stiffnesses (validated)."""
        p = self.params
        n_sec = p.n_sections
        self._ratio = np.ones(n_sec) if p.axial_length_ratio is None else np.asarray(p.axial_length_ratio, float)
        self._k_series = (
            np.full(n_sec, np.inf) if p.axial_series_stiffness_n_m is None
            else np.asarray(p.axial_series_stiffness_n_m, dtype=float)
        )
        for axial_name, axial, valid in (
            ("axial_length_ratio (>= 1)", self._ratio, self._ratio >= 1.0),
            ("axial_series_stiffness_n_m (> 0)", self._k_series, self._k_series > 0.0),
        ):
            if axial.shape != (n_sec,) or not np.all(valid):
                raise ValueError(f"{axial_name} must have shape {(n_sec,)} with every entry valid, got {axial}")
        self._has_series = bool(np.any(np.isfinite(self._k_series)))

    def _strain_groups(self) -> None:
        """Sections sharing one tension: indicator ``_G`` (n_groups, n_sections) and each group's lead."""
        p = self.params
        n_sec = p.n_sections
        group = np.arange(n_sec) if p.strain_group is None else np.asarray(p.strain_group, dtype=np.int64)
        if group.shape != (n_sec,):
            raise ValueError(f"strain_group must have shape {(n_sec,)}, got {group.shape}")
        ids = list(dict.fromkeys(group.tolist()))
        self._G = np.array([group == g for g in ids], dtype=float)  # (n_groups, n_sections)
        self._lead = np.array([int(np.argmax(group == g)) for g in ids], dtype=np.int64)
        self._grouped = len(ids) < n_sec

    def _vertical_structure(self) -> None:
        """Vertical DOFs: end coefficients, per-section stiffness and lumped-mass patterns, constant extras,
        and the incidence ``_inc`` of section ends on vertical DOFs (e_u = −(u @ inc)/L)."""
        p = self.params
        n_sec = p.n_sections
        self._general_vertical = (
            p.vertical_top_coef is not None
            or p.vertical_bot_coef is not None
            or p.vertical_extra_M is not None
            or p.vertical_lump_rope_mass
        )
        self._top_coef = np.zeros((self.n_vert, n_sec))
        self._bot_coef = np.zeros((self.n_vert, n_sec))
        self._MV = np.zeros((n_sec, self.n_vert, self.n_vert))
        self._KV = np.zeros((n_sec, self.n_vert, self.n_vert))
        self._mv_sqrt = np.zeros(self.n_vert)
        self._kv_extra = np.zeros((self.n_vert, self.n_vert))
        if self.n_vert:
            vb = self.vert_base
            self._M0[vb:, vb:] += np.diag(p.vertical_mass_kg)
            # vertical stiffness pattern per section: n EA / L times [[1,-1],[-1,1]] on (top, bot)
            if p.vertical_top_coef is None and p.vertical_bot_coef is None:
                for i in range(n_sec):
                    t, bt = p.vertical_top[i], p.vertical_bot[i]
                    for a, sa in ((t, 1.0), (bt, -1.0)):
                        for c, sc in ((t, 1.0), (bt, -1.0)):
                            if a >= 0 and c >= 0:
                                self._KV[i, a, c] += sa * sc
                    if t >= 0:
                        self._top_coef[t, i] = 1.0
                    if bt >= 0:
                        self._bot_coef[bt, i] = 1.0
            else:
                shape = (self.n_vert, n_sec)
                coefs = (("vertical_top_coef", p.vertical_top_coef), ("vertical_bot_coef", p.vertical_bot_coef))
                for name, arr in coefs:
                    if arr is None or np.shape(arr) != shape:
                        raise ValueError(f"{name} must have shape {shape} (give both end coefficient matrices)")
                assert p.vertical_top_coef is not None and p.vertical_bot_coef is not None
                self._top_coef = np.array(p.vertical_top_coef, dtype=float)
                self._bot_coef = np.array(p.vertical_bot_coef, dtype=float)
                for i in range(n_sec):
                    diff = self._bot_coef[:, i] - self._top_coef[:, i]
                    self._KV[i] = np.outer(diff, diff)
            if p.vertical_lump_rope_mass:
                for i in range(n_sec):
                    t_c, b_c = self._top_coef[:, i] / self._ratio[i], self._bot_coef[:, i] / self._ratio[i]
                    self._MV[i] = 0.5 * (np.outer(t_c, t_c) + np.outer(b_c, b_c))
            extras = ((self._M0, "vertical_extra_M"), (self._C0, "vertical_extra_C"), (self._K0, "vertical_extra_K"))
            for mat, name in extras:
                extra = getattr(p, name)
                if extra is not None:
                    if np.shape(extra) != (self.n_vert, self.n_vert):
                        raise ValueError(f"{name} must have shape {(self.n_vert, self.n_vert)}")
                    mat[vb:, vb:] += extra
            self._mv_sqrt = np.sqrt(p.vertical_mass_kg)
            if p.vertical_extra_K is not None:
                self._kv_extra = np.asarray(p.vertical_extra_K)
        # incidence of section ends on vertical DOFs: +1 bottom, -1 top
        # (with end coefficients: bottom minus top coefficient vector of each section)
        self._inc = np.zeros((self.n_vert, n_sec))
        if p.vertical_top_coef is not None and self.n_vert:
            self._inc = self._bot_coef - self._top_coef
        for i in range(n_sec if self.n_vert and p.vertical_top_coef is None else 0):
            if p.vertical_top[i] >= 0:
                self._inc[p.vertical_top[i], i] -= 1.0
            if p.vertical_bot[i] >= 0:
                self._inc[p.vertical_bot[i], i] += 1.0
        if self._grouped and self.n_vert:
            followers = np.setdiff1d(np.arange(n_sec), self._lead)
            if np.any(self._inc[:, followers]) or np.any(self._MV[followers]):
                raise ValueError("strain_group: only a group's first section may carry vertical end coefficients")

    def _stretching_scatter(self) -> None:
        """Rope totals and the maps of the stretching terms: lateral section entries → DOF rows, and the
        rows / columns of each section's coefficients in the strain gradient."""
        p = self.params
        self._nEA = p.n_ropes * p.ea_one_rope_n
        self._nm = p.n_ropes * p.mass_per_length_kg_m
        flat = self.ext.reshape(-1)
        self._scatter_lat = np.zeros((self.n_dof, flat.size))
        keep = np.nonzero(flat < self.n_dof)[0]
        self._scatter_lat[flat[keep], keep] = 1.0
        self._grad_rows = np.broadcast_to(np.arange(p.n_sections)[None, :, None], self.ext.shape).reshape(-1)
        self._grad_cols = flat

    # ------------------------------------------------------------------
    def _viscous_damping(self, fr: InputFrame, c_n_s_m2: Array) -> tuple[Array, Array]:
        """Extended C and K parts, ``(n_dof, n_ext)``, of the viscous damping c V_t|z on every rope."""
        n, ne = self.n_dof, self.n_ext
        cl = c_n_s_m2 * self.params.n_ropes * fr.length_m
        cv = (cl @ self._GM).reshape(n, ne)  # same pattern as the mass: c n L P0
        kk = np.zeros((self.params.n_sections, len(CSlot)))
        kk[:, CSlot.CORIOLIS_C0] = cl * fr.z_top_rate_m_s / fr.length_m  # D0: the top end's motion
        kk[:, CSlot.CORIOLIS_C1] = -cl * fr.length_rate_m_s / fr.length_m  # D1: the stretching basis
        kv = (kk.reshape(-1) @ self._GC).reshape(n, ne)
        return cv, kv

    def lateral_damping_per_mode(self, fr: InputFrame) -> Array:
        """Modal rope damping per unit ζ and mode number, N·s/m, ``(n_sections,)``: referred to each
        section's own first mode (:mod:`.damping`, docs/model.md "Damping")."""
        p = self.params
        return damping_per_mode(self._f1_ratio, fr.tension_top_n, fr.tension_bot_n, p.mass_per_length_kg_m, p.n_ropes)

    def reset_damping_cache(self) -> None:
        """Forget the vertical modal damping so the next assembly recomputes it."""
        self._cv_lengths = None

    @property
    def rhs_evaluations(self) -> int:
        return self._n_rhs

    def coefficients(self, fr: InputFrame) -> tuple[Array, Array, Array]:
        """Scalar multipliers of the M, C, K pattern matrices at one instant, flat ``[section, slot]``."""
        p = self.params
        L, Ld, Ldd = fr.length_m, fr.length_rate_m_s, fr.length_acc_m_s2
        nm = self._nm
        alpha = fr.z_top_rate_m_s - fr.w_m_s  # = L c0
        c0 = alpha / L
        c1 = -Ld / L
        c0dot = (fr.z_top_acc_m_s2 - fr.w_rate_m_s2) / L - alpha * Ld / L**2
        c1dot = -Ldd / L + Ld**2 / L**2
        d0 = c0dot + c0 * c1
        d1 = c1dot + c1 * c1
        mL = nm * L
        damp = p.lateral_damping_ratio * self.lateral_damping_per_mode(fr)
        n_sec = p.n_sections
        cm = mL
        cc = np.empty((n_sec, len(CSlot)))
        cc[:, CSlot.CORIOLIS_C0] = 2 * mL * c0
        cc[:, CSlot.CORIOLIS_C1] = 2 * mL * c1
        cc[:, CSlot.DAMPING_IN_PLANE] = damp[0]
        cc[:, CSlot.DAMPING_OUT_OF_PLANE] = damp[1]
        ck = np.empty((n_sec, len(KSlot)))
        ck[:, KSlot.CENTRIFUGAL_C0C0] = mL * c0**2
        ck[:, KSlot.CENTRIFUGAL_C0C1] = 2 * mL * c0 * c1
        ck[:, KSlot.CENTRIFUGAL_C1C1] = mL * c1**2
        ck[:, KSlot.CONVECTIVE_D0] = mL * d0
        ck[:, KSlot.CONVECTIVE_D1] = mL * d1
        ck[:, KSlot.TENSION_TOP] = p.n_ropes * fr.tension_top_n / L
        ck[:, KSlot.TENSION_GRADIENT] = p.n_ropes * (fr.tension_bot_n - fr.tension_top_n) / L
        return cm, cc.reshape(-1), ck.reshape(-1)

    def boundary_motion(self, fr: InputFrame) -> Array:
        """Prescribed end displacements, shape ``(n_slots, 3)``: [x, ẋ, ẍ] per slot."""
        out = fr.end_xi[self._slot_pl, self._slot_sec, self._slot_end].copy()
        out[self._slot_ground] = 0.0
        return out

    def matrices(self, fr: InputFrame) -> tuple[Matrices, Array]:
        """M, C, K and F at one instant; also the prescribed boundary motion ``(n_slots, 3)``."""
        n, ne = self.n_dof, self.n_ext
        cm, cc, ck = self.coefficients(fr)
        Me = (cm @ self._GM).reshape(n, ne)
        Ce = (cc @ self._GC).reshape(n, ne)
        Ke = (ck @ self._GK).reshape(n, ne)
        bnd = self.boundary_motion(fr)
        F = -(Me[:, n:] @ bnd[:, 2] + Ce[:, n:] @ bnd[:, 1] + Ke[:, n:] @ bnd[:, 0])
        cvisc = self.params.lateral_viscous_damping_n_s_m2
        if cvisc is not None:  # c (U_t + (ż_top/L − s L̇/L) U_s) projected, with its boundary columns
            Cv, Kv = self._viscous_damping(fr, cvisc)
            F -= Cv[:, n:] @ bnd[:, 1] + Kv[:, n:] @ bnd[:, 0]
            Ce = Ce + Cv
            Ke = Ke + Kv
        M = Me[:, :n] + self._M0
        C = Ce[:, :n] + self._C0
        K = Ke[:, :n] + self._K0
        for pl, d, junc, i, e in self._junc_idx:
            if junc.to_building:
                xi = fr.end_xi[pl, i, e]
                F[d] += junc.stiffness_n_m * xi[0] + junc.damping_n_s_m * xi[1]
        if self.n_vert:
            vb = self.vert_base
            k_ax = self.axial_stiffness_n_m(fr)
            kv = np.tensordot(k_ax, self._KV, axes=1)
            K[vb:, vb:] += kv
            if self.params.vertical_lump_rope_mass:
                M[vb:, vb:] += np.tensordot(self._nm * self._ratio * fr.length_m, self._MV, axes=1)
            r = self.params.vertical_rigid_mode
            if r is not None:
                mr = M[vb:, vb:] @ r
                F[vb:] -= mr * fr.car[2]
                d = self.params.vertical_feedforward_dof
                if d >= 0:
                    F[vb + d] += float(r @ mr) / r[d] * fr.car[2]
            sd = self.params.vertical_section_damping
            if sd is not None:
                c_sec = 2.0 * sd[0] * np.sqrt(k_ax * sd[1])
                C[vb:, vb:] += np.tensordot(c_sec, self._KV, axes=1)
            else:
                # modal damping changes slowly with the lengths: refresh it when any length moved by
                # CV_REFRESH_REL_LENGTH
                lengths = fr.length_m
                stale = self._cv_lengths is None or bool(
                    np.max(np.abs(lengths / self._cv_lengths - 1.0)) > CV_REFRESH_REL_LENGTH
                )
                if stale:
                    if self._general_vertical:
                        self._cv = self.vertical_damping(kv + self._kv_extra, M[vb:, vb:])
                    else:
                        self._cv = self.vertical_damping(kv)
                    self._cv_lengths = lengths.copy()
                C[vb:, vb:] += self._cv
        return Matrices(M, C, K, F), bnd

    def vertical_damping(self, kv: Array, mv: Array | None = None) -> Array:
        """Modal damping matrix of the vertical masses for stiffness ``kv`` (ratio ζ_long).

        ``mv``: a full vertical mass matrix (generalised vertical structure);
        default the diagonal ``vertical_mass_kg``. With ``mv`` the modes are
        those of ``(kv, mv)`` and C = M Φ diag(2 ζ ω) Φᵀ M (Φ mass-normalised).
        """
        zeta = self.params.vertical_damping_ratio
        if zeta == 0.0:
            return np.zeros_like(kv)
        if mv is not None:
            lam, phi = scipy.linalg.eigh(kv, mv)
            omega = np.sqrt(np.clip(lam, 0.0, None))
            mp = mv @ phi
            out: Array = (mp * (2.0 * zeta * omega)) @ mp.T
            return out
        s = self._mv_sqrt
        kt = kv / np.outer(s, s)
        lam, phi = np.linalg.eigh(kt)
        omega = np.sqrt(np.clip(lam, 0.0, None))
        ct = (phi * (2.0 * zeta * omega)) @ phi.T
        return ct * np.outer(s, s)

    def extended(self, q: Array, bnd: Array) -> Array:
        """Coordinates followed by the prescribed end displacements, shape ``(n_ext,)``."""
        return np.concatenate([q, bnd[:, 0]])

    def section_coeffs(self, x_ext: Array) -> Array:
        """Galerkin coefficients of every section, shape ``(2, n_sections, N + 2)``."""
        return x_ext[self.ext]

    def axial_stiffness_n_m(self, fr: InputFrame) -> Array:
        """Axial stiffness of each section's sling, all ropes, N/m: n EA / (r L) in series with the
        terminals and pulleys; exactly n EA / L for a 1:1 section with rigid ends. Shape ``(n_sections,)``."""
        rope = self._nEA / (self._ratio * fr.length_m)
        if not self._has_series:
            return rope
        out: Array = rope / (1.0 + rope / self._k_series)  # 1 / (1/k_rope + 1/k_series); 1/inf = 0
        return out

    def strains(self, fr: InputFrame, x_ext: Array) -> tuple[Array, Array]:
        """Dynamic rope strain of each section and its slope (stretching) part, shapes ``(n_sections,)``.

        The strain is the dynamic tension over n EA: e = k (δ_u + S) / (n EA), k the axial
        stiffness, δ_u the sling's elongation from its end displacements and S = ½ ∫ V_z² + W_z² dz
        the section's stretching by its lateral slopes (for a 1:1 section with rigid ends
        e = δ_u / L + S / L, docs/model.md §6).
        """
        e, slope, _ = self._strain_parts(fr, x_ext)
        return e, slope

    def dynamic_tension_per_rope_n(self, fr: InputFrame, x_ext: Array) -> Array:
        """Dynamic tension EA e of one rope of each section (before slack clipping), N, ``(n_sections,)``."""
        e, _ = self.strains(fr, x_ext)
        out: Array = self.params.ea_one_rope_n * e
        return out

    def _strain_parts(self, fr: InputFrame, x_ext: Array) -> tuple[Array, Array, Array]:
        a = x_ext[self.ext]
        a0a = a @ self.basis.A0
        quad = (a * a0a).sum(axis=(0, 2))
        L = fr.length_m
        flex = self.axial_stiffness_n_m(fr) / self._nEA  # 1 / L for a rigid-ended 1:1 section
        stretch = quad / (2.0 * L)  # S_i = ½ ∫ (V_z² + W_z²) dz, m
        elong = -(x_ext[self.vert_base : self.vert_base + self.n_vert] @ self._inc) if self.n_vert else 0.0
        if self._grouped:  # one tension per sling: the lead's stiffness on the whole group's elongation
            G, f_lead = self._G, flex[self._lead]
            s_g = G @ stretch
            u_g = G @ elong if self.n_vert else 0.0
            slope = G.T @ (f_lead * s_g)
            e = G.T @ (f_lead * (s_g + u_g))
            return e, slope, a0a
        slope = stretch * flex
        e = slope + elong * flex
        return e, slope, a0a

    def strain_floor(self, fr: InputFrame) -> Array:
        """Lowest dynamic strain each section can carry: the rope goes slack at e = −T_min/EA, ``(n_sections,)``."""
        return -np.minimum(fr.tension_top_n, fr.tension_bot_n) / self.params.ea_one_rope_n

    def _clipped(self, fr: InputFrame, e: Array) -> tuple[Array, NDArray[np.bool_]]:
        """The carried strain (ropes cannot push: clipped at the slack floor) and the slack mask."""
        if not self.params.slack_clip:
            return e, np.zeros(e.shape, dtype=bool)
        floor = self.strain_floor(fr)
        if self._grouped:  # a sling is slack where its lowest tension anywhere reaches zero
            floor = self._G.T @ np.where(self._G > 0.0, floor[None, :], -np.inf).max(axis=1)
        slack = e < floor
        return np.where(slack, floor, e), slack

    def nonlinear_force(self, fr: InputFrame, x_ext: Array) -> Array:
        """f_nl(t, q): the stretching terms, shape ``(n_dof,)``.

        A rope cannot push: where e would take a section's total tension below
        zero the carried strain is held at the slack floor (the section goes
        slack, its lateral stiffness vanishes and its end masses are freed of
        it), which also removes the linear vertical stiffness K carries for it.
        """
        if not self.params.nonlinear:
            return np.zeros(self.n_dof)
        e, slope, a0a = self._strain_parts(fr, x_ext)
        e_c, _ = self._clipped(fr, e)
        lat = -(self._nEA * e_c / fr.length_m)[None, :, None] * a0a
        out = self._scatter_lat @ lat.reshape(-1)
        if self.n_vert:
            out[self.vert_base :] += self._inc @ (self._nEA * (slope + e_c - e))
        return out

    def nonlinear_jacobian(self, fr: InputFrame, x_ext: Array) -> Array:
        """∂f_nl/∂q, shape ``(n_dof, n_dof)`` (symmetric).

        The total stretching force is −∂/∂x Σ k_i δ_i²/2 (δ_i = the sling's
        elongation, k_i its axial stiffness, n EA e_i = k_i δ_i), whose Jacobian is
        −Σ_i k_i (∇δ_i ∇δ_iᵀ + δ_i ∇²δ_i) with ∇δ_i = (A0 a)/L_i on the
        section's coefficients and ∓ the end coefficients on its end masses,
        ∇²δ_i = A0/L_i (so k_i δ_i ∇²δ_i = n EA e_i A0 / L_i).
        f_nl leaves out the linear vertical stiffness (it is in K), so the
        vertical–vertical block of ∇e ∇eᵀ is dropped; a slack section carries
        a constant strain: only its e ∇²e term is left, and K's vertical
        stiffness for it is cancelled.
        """
        n = self.n_dof
        if not self.params.nonlinear:
            return np.zeros((n, n))
        e, _, a0a = self._strain_parts(fr, x_ext)
        e_c, slack = self._clipped(fr, e)
        L = fr.length_m
        k_ax = self.axial_stiffness_n_m(fr)
        grad = np.zeros((self.params.n_sections, self.n_ext))
        grad[self._grad_rows, self._grad_cols] = (a0a / L[None, :, None]).reshape(-1)
        if self.n_vert:
            grad[:, self.vert_base : self.vert_base + self.n_vert] = -self._inc.T
        gd = grad[:, :n]
        w = np.where(slack, 0.0, k_ax)
        if self._grouped:  # ∇δ_g = Σ_{i in g} ∇δ_i, weighted by the lead's stiffness
            gd, w = self._G @ gd, w[self._lead]
        J = -(gd.T * w) @ gd
        if self.n_vert:
            vb = self.vert_base
            J[vb:, vb:] = np.tensordot(np.where(slack, k_ax, 0.0), self._KV, axes=1)
        J -= ((self._nEA * e_c / L) @ self._GA0).reshape(n, self.n_ext)[:, :n]
        return J

    def rhs(self, t: float, x: Array, inputs: Inputs) -> Array:
        """First-order form ẋ = f(t, x) with x = [q, q̇] (solves the mass matrix)."""
        n = self.n_dof
        fr = inputs.frame(t)
        mats, bnd = self.matrices(fr)
        q, v = x[:n], x[n:]
        f = mats.F - mats.C @ v - mats.K @ q + self.nonlinear_force(fr, self.extended(q, bnd))
        self._n_rhs += 1
        return np.concatenate([v, np.linalg.solve(mats.M, f)])

    # ---- derived fields --------------------------------------------------
    def displacement_field(self, fr: InputFrame, q: Array, s: Array, shape: ModeShape | None) -> tuple[Array, Array]:
        """Rope displacement at relative positions s of every section.

        Returns ``(absolute, relative)`` each of shape ``(2, n_sections, len(s))``:
        V (and W) in the building-fixed frame, and V − ξ(z), the displacement
        relative to the shaft walls at that height (what hits the walls).
        """
        bnd = self.boundary_motion(fr)
        a = self.section_coeffs(self.extended(q, bnd))
        phi = shape_matrix(self.params.n_modes, s)
        absolute = a @ phi.T
        z = fr.z_top_m[:, None] - np.outer(fr.length_m, s)
        if shape is None:
            return absolute, absolute.copy()
        psi = shape.value((z / self.params.building_height_m).reshape(-1))
        xi = psi.reshape(z.shape)[None, :, :] * fr.sway[:, 0][:, None, None]
        return absolute, absolute - xi


def rhs(t: float, x: Array, inputs: Inputs, params: RopeCarModel) -> Array:
    """The one dynamics signature: ẋ = f(t, x, inputs, params) for x = [q, q̇]."""
    return params.rhs(t, x, inputs)
