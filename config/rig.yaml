# The thesis rope rig at the National Lift Tower (Ch. 3): one 32.7 m rope with
# a 68 kg end mass on a lateral frame spring, excited at the top.
kind: rig
installation:
  name: thesis-rig
  gravity_m_s2: 9.81
  rope:
    length_m: 32.70
    mass_per_length_kg_m: 1.25
    axial_stiffness_n: 2.276e7
    damping_ratio_in_plane: 0.010
    damping_ratio_out_of_plane: 0.003
  end_mass_kg: 68.0               # 66 kg plus half the frame's equivalent mass
  frame_stiffness_in_plane_n_m: 4.354e5
  longitudinal_damping_ratio: 1.0 # critical
scenario:
  model:
    n_modes: 4                    # in-plane f1-f3 within 0.05 % of the exact Bessel values, f4 +1.27 % (needs 5; test_convergence_exact.py)
    nonlinear: true
    vertical: true
  excitation:
    in_plane: {amplitude_m: 0.005, freq_hz: 0.40}
    out_of_plane: {amplitude_m: 0.0, freq_hz: 0.40}
  duration_s: 300.0
