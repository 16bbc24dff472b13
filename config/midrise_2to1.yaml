# A 2:1 lift in a 100 m residential tower, with seed 001's vertical structure
# (machine on silent blocks, car on isolation blocks, passengers, a car and a
# counterweight pulley, end terminals) coupled to the rope model. Illustrative
# values (no source gives this installation): 6 x 10 mm suspension ropes,
# 1500 kg car with load, 2.5 m/s drive, first building mode 0.46 Hz.
# Sections susp_car / susp_cw are the falls over the traction sheave (rope
# speed 2 v); the dead-end falls (rope at rest) are sections susp_car_fall2 /
# susp_cw_fall2 sharing their sling's tension (lateral_falls: all); the twin
# publishes the first four. SI units; every key carries its unit.
kind: lift
installation:
  name: midrise-2to1
  gravity_m_s2: 9.81
  geometry:
    sheave_height_m: 98.0         # h0, traction sheave (and hitches, diverters) above the bottom landing
    travel_m: 90.0                # h_trav
    comp_sheave_depth_m: 3.0      # b1
    diverter_drop_m: 0.5          # b2
    cw_offset_m: 0.0
  suspension_ropes:
    count: 6
    mass_per_length_kg_m: 0.35    # one 10 mm rope
    axial_stiffness_n: 3.5e+6     # one rope: ~ 90 GPa x ~ 39 mm^2
    axial_stiffness_of: one_rope
    lateral_damping_ratio: 0.01
  compensating_ropes:
    count: 2
    mass_per_length_kg_m: 0.70    # one rope; 2 x 0.70 = 1.4 kg/m against 2 x 6 x 0.35 = 4.2 kg/m of suspension (partial)
    axial_stiffness_n: 7.0e+6
    axial_stiffness_of: one_rope
    lateral_damping_ratio: 0.01
  masses:
    car_kg: 1500.0                # car with half load (the passengers of the vertical config included)
    comp_sheave_kg: 600.0
    counterweight_kg: 1750.0
    vertical_damping_ratio: 0.10  # the compensating ropes' axial dashpots (seed 001 elements elsewhere)
  guides:
    in_plane_stiffness_n_m: 40000.0
    out_of_plane_stiffness_n_m: 40000.0
    damping_ratio: 0.0
  building:
    height_m: 100.0
    mode_shape: cubic
  clearances:
    susp_car: {in_plane_m: 0.30, out_of_plane_m: 0.25, travelling_cable_m: 0.20}
    comp_car: {in_plane_m: 0.30, out_of_plane_m: 0.25}
    comp_cw: {in_plane_m: 0.30, out_of_plane_m: 0.25}
    susp_cw: {in_plane_m: 0.30, out_of_plane_m: 0.25, neighbour_rope_m: 0.15}
  floors_m: [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0]
scenario:
  model:
    n_modes: 4                    # from `liftsim frequencies`: modes 1-3 within 0.1 % along the travel; f4 needs 5
    guides: auto
    nonlinear: true
    vertical: true
    vertical_model: seed001
    vertical_config: vertical_2to1.yaml   # roping 2:1, pulleys, terminals, mounts, passengers
    vertical_drive: speed_controller      # PI speed loop on the sheave, tuned to 1.5 Hz
    speed_controller_bandwidth_hz: 1.5
    lateral_falls: all                    # every fall of each 2:1 sling swings (sheave: only the sheave falls)
  sway:
    kind: harmonic
    in_plane: {amplitude_m: 0.15, freq_hz: 0.46}
    out_of_plane: {amplitude_m: 0.08, freq_hz: 0.43}
  drive:
    v_max_m_s: 2.5
    a_max_m_s2: 1.0
    j_max_m_s3: 1.0
  trip:
    kind: trip
    start_m: 0.0
    target_m: 90.0
    dwell_s: 5.0
