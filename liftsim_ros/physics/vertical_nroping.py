"""Discrete vertical model of a traction lift with n:1 roping (Alonso & Herrera 2016).

The ElevaCAD model: rigid bodies moving vertically, joined by spring/damper
elements, in mass-matrix form ``M(y) q̈ + C(y) q̇ + K(y) q = F(t)``.

Degrees of freedom (``q``, metres, upward positive; the active subset is
``dof_names(params)``):

====== ========================================================================
alpha_r_m  ``αR``, displacement of a point on the traction-sheave periphery
           (positive hauls the car-side rope in, i.e. lifts the car)
y_ma_m     machine (stator + bedplate) on its silent blocks ``k_MA, c_MA``
y_fr_m     car frame
y_ca_m     car, on ``n_ib`` isolation blocks: ``k_CA = n_ib k_ib``
y_pa_m     passengers (only if ``passengers.count > 0``): ``k_PA = n_P k_1p``,
           ``k_1p`` the series of body, shoe and floor stiffness
y_cw_m     counterweight
y_cs_m     compensating (tension) sheave (only if ``compensation`` is given)
====== ========================================================================

Reference configuration ``q = 0``: every element unstretched, car at the bottom
landing.  The rigid travel mode ``q = y (n, 0, 1, 1, 1, −1, ½·0)`` strains
nothing; ``K`` acts on element elongations only.

Elements (each one a row ``B`` with elongation ``e = B q``; ``K = Σ k BᵀB``,
``C = Σ c BᵀB``):

- car sling ``e_f = αR + n y_MA − n y_FR`` and counterweight sling
  ``e_c = −αR + n y_MA − n y_CW`` (rope-direction elongations).  The sheave,
  the rope hitches and the top diverter pulleys sit on the machine bedplate
  (paper fig. 1: drive, diverter pulley and bed isolated together), so a
  machine displacement changes each sling by ``n y_MA``.  Stiffness: ``n_R``
  ropes ``EA/l``, ``n_R`` end terminals and that sling's diverter pulleys in
  series (:func:`liftsim_ros.physics.roping.sling_rope_direction_stiffness_n_m`);
  car-referred this is ``k_FR = n² k_f`` (paper eq. 12, Table 1).  Lengths from
  the car position ``y``: ``l_f = s0f + n (h − y)``, ``l_c = s0c + n y`` (eq. 9).
  Damping: ``c = 2 ς sqrt(k m_s / n²)``, i.e. the suspended mass ``m_s``
  (``m_FR + m_CA + m_PA`` resp. ``m_CW``, as in the paper's single-rope test)
  bouncing on its sling has damping ratio ``ς``, the single-rope damping
  factor.  End terminals and pulleys are treated as springs only.
- machine silent blocks ``e = y_MA`` (to the building).
- car isolation blocks ``e = y_CA − y_FR``; passengers ``e = y_PA − y_CA``.
- compensating ropes, 1:1 from car frame round the free tension sheave to the
  counterweight: ``e_k = y_FR + y_CW − 2 y_CS``, stiffness ``n_C EA_c/(l_kf+l_kc)``
  (uniform tension round a frictionless sheave; the loop length does not depend
  on car position), damping ratio ``ζ_c`` of the tension sheave on the loop.
- brake ``k_BR, c_BR`` on ``αR`` (relative to the stator, to an anchor) and
  buffer / safety gear ``k_EM, c_EM`` on ``y_FR`` (to an anchor): switched on by
  :class:`VerticalInputs`, off in normal running.

Masses (kinetic energy, hence ``M`` symmetric positive definite):
``M(1,1) = I_RM/R² + Σ I_d/r_d²`` (paper eq. 8, every diverter pulley counted at
the sheave rim speed, as in Table 1's ``M(1,1)`` row).  Half of each sling's rope
mass ``m_mf = n_R ρA l_f`` (``m_mc`` likewise, eq. 4) is lumped on the car frame
(counterweight); the other half on the sling's top node, whose car-equivalent
displacement is ``αR/n + y_MA`` (``−αR/n + y_MA`` on the counterweight side).
For ``n = 1`` this is exactly the paper's lumping (``(m_mf + m_mc)/2`` in
``M(1,1)`` and on the machine; gravity torque ``(m_mc − m_mf) g R / 2``); for any
``n`` it makes the model's static holding torque equal Table 1's
``(m_FR + m_CA + m_PA + m_mf − m_CW − m_mc) g R / n`` exactly (a real n:1 sling
hands the weight of all but the last fall to the hitches).  Half of each
compensating-rope fall is lumped on its upper end, half on the tension sheave.

Drive: either a torque ``T(t)`` [N m] or a PI(D) speed controller on the sheave
periphery following position/velocity setpoint callables
(:class:`SpeedController`).  The generalised force on ``αR`` is ``T / R``.

Lengths (and with them ``M``, ``C``, ``K`` and the rope weights) follow the car
position ``y = αR / n`` of the state, or stay frozen at
``VerticalInputs.frozen_car_position_m`` (linear time-invariant system: the
"instantaneous" model whose eigenfrequencies :func:`natural_frequencies_hz`
returns).  With moving lengths the coefficients are updated quasi-statically
(as in the paper); no ``dM/dt`` terms are kept.

Layout: the parameters live in :mod:`.vertical_parameters`, the assembly and dynamics in
:mod:`.vertical_assembly`, reading a YAML file in :mod:`.vertical_loading`; this module
gathers them under one name (``from liftsim_ros.physics import vertical_nroping as vn``).
"""

from __future__ import annotations

from liftsim_ros.physics.vertical_assembly import (
    SpeedController,
    StaticEquilibrium,
    VerticalInputs,
    VerticalSystem,
    assemble,
    dof_names,
    drive_torque_nm,
    generalized_force,
    mechanical_energy_j,
    modal_analysis,
    natural_frequencies_hz,
    rhs,
    rigid_travel_mode,
    rope_masses_kg,
    sling_lengths_m,
    speed_controller_gains,
    static_drive_torque_nm,
    static_equilibrium,
)
from liftsim_ros.physics.vertical_loading import (
    load_vertical_params,
    vertical_params_from_mapping,
)
from liftsim_ros.physics.vertical_parameters import (
    CAR,
    COMP_SHEAVE,
    COUNTERWEIGHT,
    DOF_NAMES,
    FRAME,
    MACHINE,
    PASSENGERS,
    SHEAVE,
    BrakeBufferParams,
    CompensationParams,
    DiverterPulley,
    InstallationParams,
    MassParams,
    MountParams,
    PassengerParams,
    RopingParams,
    VerticalParams,
)

__all__ = [
    "CAR",
    "COMP_SHEAVE",
    "COUNTERWEIGHT",
    "DOF_NAMES",
    "FRAME",
    "MACHINE",
    "PASSENGERS",
    "SHEAVE",
    "BrakeBufferParams",
    "CompensationParams",
    "DiverterPulley",
    "InstallationParams",
    "MassParams",
    "MountParams",
    "PassengerParams",
    "RopingParams",
    "SpeedController",
    "StaticEquilibrium",
    "VerticalInputs",
    "VerticalParams",
    "VerticalSystem",
    "assemble",
    "dof_names",
    "drive_torque_nm",
    "generalized_force",
    "load_vertical_params",
    "mechanical_energy_j",
    "modal_analysis",
    "natural_frequencies_hz",
    "rhs",
    "rigid_travel_mode",
    "rope_masses_kg",
    "sling_lengths_m",
    "speed_controller_gains",
    "static_drive_torque_nm",
    "static_equilibrium",
    "vertical_params_from_mapping",
]
