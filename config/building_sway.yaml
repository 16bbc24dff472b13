# building_sway: machine-room sway S(t) (m) for the twin. SI units.
building_sway:
  ros__parameters:
    case: ""                     # lift YAML ("" = embedded thesis high-rise)
    source: ""                   # harmonic | stochastic | live | replay ("" = the case's sway kind)
    rate_hz: 50.0                # output rate of the synthetic sources
    estimate_rate_hz: 1.0        # /building/sway/estimate
    # harmonic overrides (< 0: take the case's value)
    amp_in_plane_m: -1.0
    freq_in_plane_hz: -1.0
    amp_out_of_plane_m: -1.0
    freq_out_of_plane_hz: -1.0
    ramp_s: 0.0                  # C2 ramp-in of the harmonic sway (0: none)
    record_s: 600.0              # stochastic: record length (periodic beyond)
    # live: /building/sway/accel (sensor_msgs/Imu, m/s^2)
    sensor_rate_hz: 50.0         # the double integrator's rate: samples at any rate (1 Hz..10 kHz) are resampled onto it
    highpass_hz: 0.05            # drift-removal cut-off, well below the building frequency
    max_abs_m_s2: 5.0            # |a| above this is rejected ("magnitude")
    max_gap_s: 0.5               # a longer gap restarts the stream ("gap")
    stale_after_s: 2.0           # no accepted sample this long: STALE, nothing published
    max_future_s: 0.25           # a sample stamped further ahead of the node's clock is rejected (never the reference)
    # replay: recorded displacement (geometry_msgs/Vector3Stamped, m) remapped by the player
    replay_topic: /replay/building/sway/displacement
    max_displacement_m: 5.0
    window_s: 60.0               # sway estimator window
