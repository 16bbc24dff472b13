# The thesis high-rise case (Ch. 4 stationary, Ch. 5 moving): 1:1 roping,
# 6 suspension + 6 compensating ropes, 236 m travel, harmonic building sway.
# SI units; every key carries its unit. A value may also be written as a
# string with its unit, e.g. "248 m"; a wrong unit is an error.
kind: lift
installation:
  name: thesis-highrise
  gravity_m_s2: 9.81
  geometry:
    sheave_height_m: 248.0        # h0, traction-sheave centre above the bottom landing
    travel_m: 236.0               # h_trav
    comp_sheave_depth_m: 8.30     # b1, compensating-sheave centre below the bottom landing
    diverter_drop_m: 0.50         # b2, traction sheave to diverter pulley (cw side)
    cw_offset_m: 0.0              # c0 in z_cw = h_trav - ht + c0 (cw at top when car at bottom)
  suspension_ropes:
    count: 6
    mass_per_length_kg_m: 2.15    # one rope
    # The thesis gives EA = 95 276 193 N. Its published vertical frequencies
    # (1.074 / 5.3085 / 8.4475 Hz with the car at the bottom) are reproduced
    # exactly when this is the stiffness of the whole set of six ropes; read as
    # one rope's, every vertical frequency is sqrt(6) higher. A 2.15 kg/m steel
    # rope has EA of roughly 15-20 MN, which also points to the rope set.
    axial_stiffness_n: 95276193
    axial_stiffness_of: rope_set  # rope_set | one_rope
    lateral_damping_ratio: 0.01
  compensating_ropes:
    count: 6
    mass_per_length_kg_m: 2.15
    axial_stiffness_n: 95276193
    axial_stiffness_of: rope_set
    lateral_damping_ratio: 0.01
  masses:
    car_kg: 8600.0                # M1, with load
    comp_sheave_kg: 8000.0        # M2
    counterweight_kg: 7800.0      # M3
    vertical_damping_ratio: 0.30
  guides:
    in_plane_stiffness_n_m: 80000.0      # k1 (high); the thesis also uses 30 kN/m (low)
    out_of_plane_stiffness_n_m: 80000.0  # k2
    damping_ratio: 0.0
  building:
    height_m: 248.0               # H, machine-room level; psi(1) = 1 there
    mode_shape: cubic             # cubic | euler_bernoulli
  # Free space around each rope section, m: to the shaft walls in-plane and
  # out-of-plane, and to neighbouring ropes / the travelling cable where given.
  # (Illustrative values for a 236 m shaft; the thesis gives none.)
  clearances:
    susp_car: {in_plane_m: 0.6, out_of_plane_m: 0.4, travelling_cable_m: 0.3}
    comp_car: {in_plane_m: 0.5, out_of_plane_m: 0.4}
    comp_cw: {in_plane_m: 0.5, out_of_plane_m: 0.4}
    susp_cw: {in_plane_m: 0.6, out_of_plane_m: 0.4, neighbour_rope_m: 0.25}
  floors_m: [0.0, 20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0, 200.0, 220.0, 236.0]
scenario:
  model:
    n_modes: 4                    # from `liftsim frequencies`: modes 1-3 (all the sway reaches) within 0.1 % along the travel; f4 needs 6
    guides: auto                  # auto: on when the car is parked, off while it travels | on | off
    nonlinear: true
    vertical: true
  sway:
    kind: harmonic
    in_plane: {amplitude_m: 0.90, freq_hz: 0.30}
    out_of_plane: {amplitude_m: 0.35, freq_hz: 0.25}
  drive:
    v_max_m_s: 4.0
    a_max_m_s2: 1.8
    j_max_m_s3: 1.8
  trip:
    kind: trip                    # trip | round_trip | stationary
    start_m: 0.0
    target_m: 236.0
    dwell_s: 5.0
