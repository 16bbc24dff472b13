"""Build the model and its inputs from a validated case (lift or rig).

:func:`build_lift` and :func:`build_rig` turn a case into a
:class:`~liftsim_ros.physics.model.RopeCarModel` and an ``Inputs`` object
whose ``frame(t)`` gives section motions, quasi-static tensions and the
building motion at every rope end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from liftsim_ros.physics.config import LiftCase, RigCase
from liftsim_ros.physics.geometry import SECTION_NAMES, ShaftGeometry
from liftsim_ros.physics.model import (
    END_BUILDING,
    END_DOF,
    END_GROUND,
    Array,
    InputFrame,
    Junction,
    ModelParams,
    ModeShape,
    RopeCarModel,
)
from liftsim_ros.physics.sway import F, xi_at_moving_point
from liftsim_ros.physics.tension import SectionTensions, quasi_static_tensions

if TYPE_CHECKING:
    from liftsim_ros.physics.kernel_frames import FrameData
    from liftsim_ros.physics.vertical_nroping import VerticalParams


class CarMotion(Protocol):
    """Drive kinematics: ``sample(t) -> (pos_m, vel_m_s, acc_m_s2, jerk_m_s3)``."""

    def sample(self, t_s: float) -> tuple[float, float, float, float]: ...


class SwaySource(Protocol):
    """Machine-room displacement: ``sample(t) -> (2, 3)`` [[S, Ṡ, S̈] in-plane, out-of-plane]."""

    def sample(self, t_s: float) -> Array: ...


class UniformShape:
    """ψ ≡ 1: every point moves with the excitation (the rig's actuator)."""

    def value(self, s: F) -> F:
        return np.ones_like(s) if isinstance(s, np.ndarray) else 1.0

    def d1(self, s: F) -> F:
        return np.zeros_like(s) if isinstance(s, np.ndarray) else 0.0

    def d2(self, s: F) -> F:
        return np.zeros_like(s) if isinstance(s, np.ndarray) else 0.0


def end_building_motion(z: Array, zd: Array, zdd: Array, height_m: float, shape: ModeShape, sway: Array) -> Array:
    """ξ, ξ̇, ξ̈ at points moving along z(t) (:func:`~liftsim_ros.physics.sway.xi_at_moving_point`),
    stacked: ``z`` any shape; returns ``(2,) + z.shape + (3,)``."""
    return np.stack(xi_at_moving_point(z, zd, zdd, height_m, shape, sway), axis=-1)


@dataclass
class LiftInputs:
    """Inputs of the lift (1:1 or n:1): car kinematics, sway source and the shaft geometry."""

    case: LiftCase
    shaft: ShaftGeometry
    motion: CarMotion
    sway: SwaySource
    shape: ModeShape
    # the tensions without the rigid-body inertia (a = 0): for a model whose vertical DOFs carry it
    # (``ModelParams.vertical_rigid_mode``, the coupled seed-001 structure)
    static_tension: bool = False
    # compiled frames (physics/kernel_frames.py): True / False, or None: when the default kernel is 'numba'
    compiled_frames: bool | None = None
    _fd: FrameData | None = field(default=None, init=False, repr=False, compare=False)
    _fd_key: tuple[object, ...] | None = field(default=None, init=False, repr=False, compare=False)

    def tensions(self, t_s: float, inertial: bool | None = None) -> SectionTensions:
        """Per-rope tensions of every section at ``t_s``, with the rigid-body inertia of the profile
        (``inertial``; default: unless ``static_tension``)."""
        ht, _, a, _ = self.motion.sample(t_s)
        return self._tensions(ht, a, not self.static_tension if inertial is None else inertial)

    def _tensions(self, ht_m: float, a_m_s2: float, inertial: bool) -> SectionTensions:
        lengths = self.shaft.lengths_m(ht_m)[:4]
        ten = quasi_static_tensions(
            self.case.installation, lengths, a_m_s2 if inertial else 0.0, roping_ratio=self.shaft.roping_ratio
        )
        side = self.shaft.side_index
        return SectionTensions(ten.top_n[side], ten.bottom_n[side])

    def frame(self, t_s: float) -> InputFrame:
        """The inputs at ``t_s``: compiled (:mod:`.kernel_frames`) where the compiled kernel is the default
        and it covers these inputs, else :meth:`frame_reference` (the definition; equal to 1e-12)."""
        fd = self.frame_data()
        if fd is None:
            return self.frame_reference(t_s)
        from liftsim_ros.physics.kernel_frames import frame_blocks, input_frame

        car = np.array(self.motion.sample(t_s), dtype=np.float64).reshape(1, 4)
        sway = np.asarray(self.sway.sample(t_s), dtype=np.float64).reshape(1, 2, 3)
        fbs, xis, _ = frame_blocks(fd, car, sway)
        return input_frame(t_s, fbs[0], xis[0], car[0], sway[0])

    def frame_data(self) -> FrameData | None:
        """The compiled frame's constants (:func:`~liftsim_ros.physics.kernel_frames.frame_spec`), or None: the
        compiled frames are off (``compiled_frames`` False, or None and ``$LIFTSIM_KERNEL`` not 'numba'), or
        do not cover these inputs. Memoised on the inputs' parts (shaft, shape, case, static_tension)."""
        key = (self.case, self.shaft, self.shape, self.static_tension, self.compiled_frames)
        old = self._fd_key
        if old is None or any(a is not b for a, b in zip(old, key, strict=True)):  # (identity: the parts, kept)
            use = self.compiled_frames
            if use is None:
                from liftsim_ros.physics.stepper import default_kernel

                use = default_kernel() == "numba"
            fd = None
            if use:
                from liftsim_ros.physics.kernel_frames import frame_spec

                fd = frame_spec(self)
            self._fd, self._fd_key = fd, key
        return self._fd

    def frame_reference(self, t_s: float) -> InputFrame:
        """The inputs at ``t_s`` in plain Python: the definition the compiled frames are held to."""
        inst = self.case.installation
        ht, v, a, j = self.motion.sample(t_s)
        mo = self.shaft.motion(ht, v, a)
        ten = self._tensions(ht, a, not self.static_tension)
        sway = np.asarray(self.sway.sample(t_s), dtype=float)
        z = np.stack([mo.z_top_m, mo.z_top_m - mo.length_m], axis=1)
        zd = np.stack([mo.z_top_rate_m_s, mo.z_top_rate_m_s - mo.length_rate_m_s], axis=1)
        zdd = np.stack([mo.z_top_acc_m_s2, mo.z_top_acc_m_s2 - mo.length_acc_m_s2], axis=1)
        xi = end_building_motion(z, zd, zdd, inst.building.height_m, self.shape, sway)
        return InputFrame(
            t_s,
            mo.length_m,
            mo.length_rate_m_s,
            mo.length_acc_m_s2,
            mo.z_top_m,
            mo.z_top_rate_m_s,
            mo.z_top_acc_m_s2,
            mo.w_m_s,
            mo.w_rate_m_s2,
            ten.top_n,
            ten.bottom_n,
            xi,
            (ht, v, a, j),
            sway,
        )


def lift_params(case: LiftCase, guides_on: bool, shaft: ShaftGeometry | None = None) -> ModelParams:
    """Model constants of the lift: the four sections of :data:`SECTION_NAMES`, then the extra falls of
    an n:1 ``shaft`` built with ``falls=True`` (suspension ropes, top end on the building, bottom end on
    the car or the counterweight, one tension with their side's sheave fall: ``strain_group``)."""
    inst = case.installation
    opts = case.scenario.model
    susp, comp = inst.suspension, inst.compensating
    side = np.arange(4) if shaft is None else shaft.side_index
    names = SECTION_NAMES if shaft is None else shaft.section_names
    n_sec = len(names)
    ropes = [(susp, comp, comp, susp)[k] for k in side]
    car_end = END_DOF if guides_on else END_BUILDING
    side_kinds = [
        [END_BUILDING, car_end],
        [car_end, END_GROUND],
        [END_BUILDING, END_GROUND],
        [END_BUILDING, END_BUILDING],
    ]
    kinds = np.empty((2, n_sec, 2), dtype=np.int64)
    for p in range(2):
        kinds[p] = [side_kinds[k] for k in side]
    car_ends = ((0, 1), (1, 0), *((i, 1) for i in range(4, n_sec) if side[i] == 0))
    junctions: list[tuple[Junction, ...]] = []
    for k in (inst.guides.in_plane_stiffness_n_m, inst.guides.out_of_plane_stiffness_n_m):
        if guides_on:
            c = 2.0 * inst.guides.damping_ratio * math.sqrt(k * inst.car_kg)
            junctions.append((Junction("car", inst.car_kg, k, c, car_ends, True),))
        else:
            junctions.append(())
    zeta = np.array([[r.lateral_damping_ratio for r in ropes]] * 2)
    visc = np.array([r.viscous_damping_n_s_m2 for r in ropes])
    extra = n_sec - 4
    return ModelParams(
        n_modes=opts.n_modes,
        section_names=names,
        n_ropes=np.array([float(r.count) for r in ropes]),
        mass_per_length_kg_m=np.array([r.mass_per_length_kg_m for r in ropes]),
        ea_one_rope_n=np.array([r.axial_stiffness_one_rope_n for r in ropes]),
        lateral_damping_ratio=zeta,
        end_kind=kinds,
        junctions=(junctions[0], junctions[1]),
        vertical_names=("car", "comp_sheave", "counterweight"),
        vertical_mass_kg=np.array([inst.car_kg, inst.comp_sheave_kg, inst.counterweight_kg]),
        vertical_top=np.array([-1, 0, 2, -1] + [-1] * extra, dtype=np.int64),
        vertical_bot=np.array([0, 1, 1, 2] + [-1] * extra, dtype=np.int64),
        vertical_damping_ratio=inst.vertical_damping_ratio,
        nonlinear=opts.nonlinear,
        vertical=opts.vertical,
        building_height_m=inst.building.height_m,
        slack_clip=opts.slack == "clip",
        strain_group=side.copy() if extra else None,
        lateral_viscous_damping_n_s_m2=visc if np.any(visc > 0.0) else None,
    )


def resolve_guides(case: LiftCase, moving: bool) -> bool:
    """Guides 'auto' are on for a parked car and off while it travels (the thesis's Ch. 4 / Ch. 5)."""
    mode = case.scenario.model.guides
    return mode == "on" or (mode == "auto" and not moving)


def case_vertical(case: LiftCase) -> VerticalParams | None:
    """The seed-001 vertical installation of a case with ``vertical_model: seed001``, else None."""
    opts = case.scenario.model
    if opts.vertical_model != "seed001" or opts.vertical_config is None:
        return None
    from liftsim_ros.physics.vertical_nroping import load_vertical_params

    return load_vertical_params(opts.vertical_config)


def case_shaft(case: LiftCase, vertical: VerticalParams | None = None) -> ShaftGeometry:
    """The shaft geometry of a case, with the seed-001 roping ratio when it has one (and its extra falls
    as sections with ``scenario.model.lateral_falls: all``)."""
    vertical = vertical if vertical is not None else case_vertical(case)
    ratio = 1 if vertical is None else vertical.roping.ratio
    return ShaftGeometry(case.installation.geometry, ratio, falls=case.scenario.model.lateral_falls == "all")


def case_params(case: LiftCase, guides_on: bool, vertical: VerticalParams | None = None) -> ModelParams:
    """Model constants of a case: the thesis vertical masses, or seed 001's structure (coupled)."""
    vertical = vertical if vertical is not None else case_vertical(case)
    if vertical is None:
        return lift_params(case, guides_on)
    from liftsim_ros.physics.coupled_vertical import lift_params_nroping

    return lift_params_nroping(case, vertical, guides_on, shaft=case_shaft(case, vertical))


def build_lift(
    case: LiftCase, motion: CarMotion, sway: SwaySource, shape: ModeShape, moving: bool
) -> tuple[RopeCarModel, LiftInputs]:
    """The model and its inputs; ``scenario.model.vertical_model: seed001`` gives the coupled seed-001 vertical."""
    guides_on = resolve_guides(case, moving)
    vertical = case_vertical(case)
    params = case_params(case, guides_on, vertical)
    model = RopeCarModel(params)
    static = params.vertical and params.vertical_rigid_mode is not None
    return model, LiftInputs(case, case_shaft(case, vertical), motion, sway, shape, static_tension=static)


@dataclass
class RigInputs:
    """The rig: a stationary rope of fixed length, top end driven by the actuator."""

    case: RigCase
    sway: SwaySource

    def frame(self, t_s: float) -> InputFrame:
        inst = self.case.installation
        g = inst.gravity_m_s2
        L = np.array([inst.length_m])
        zero = np.zeros(1)
        t_bot = np.array([inst.end_mass_kg * g])
        t_top = t_bot + inst.mass_per_length_kg_m * g * inst.length_m
        sway = np.asarray(self.sway.sample(t_s), dtype=float)
        xi = np.zeros((2, 1, 2, 3))
        xi[:, 0, 0, :] = sway  # top end follows the actuator; the frame below is fixed
        return InputFrame(
            t_s, L, zero, zero, L.copy(), zero, zero, zero, zero, t_top, t_bot, xi, (0.0, 0.0, 0.0, 0.0), sway
        )


def rig_params(case: RigCase) -> ModelParams:
    inst = case.installation
    opts = case.scenario.model
    kinds = np.array([[[END_BUILDING, END_DOF]], [[END_BUILDING, END_GROUND]]], dtype=np.int64)
    frame = Junction("end_mass", inst.end_mass_kg, inst.frame_stiffness_in_plane_n_m, 0.0, ((0, 1),), False)
    return ModelParams(
        n_modes=opts.n_modes,
        section_names=("rig",),
        n_ropes=np.array([1.0]),
        mass_per_length_kg_m=np.array([inst.mass_per_length_kg_m]),
        ea_one_rope_n=np.array([inst.axial_stiffness_n]),
        lateral_damping_ratio=np.array([[inst.damping_ratio_in_plane], [inst.damping_ratio_out_of_plane]]),
        end_kind=kinds,
        junctions=((frame,), ()),
        vertical_names=("end_mass",),
        vertical_mass_kg=np.array([inst.end_mass_kg]),
        vertical_top=np.array([-1], dtype=np.int64),
        vertical_bot=np.array([0], dtype=np.int64),
        vertical_damping_ratio=inst.longitudinal_damping_ratio,
        nonlinear=opts.nonlinear,
        vertical=opts.vertical,
        building_height_m=1.0,
        slack_clip=opts.slack == "clip",
    )


def build_rig(case: RigCase, sway: SwaySource) -> tuple[RopeCarModel, RigInputs]:
    return RopeCarModel(rig_params(case)), RigInputs(case, sway)
