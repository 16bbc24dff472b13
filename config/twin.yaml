# twin: rope digital twin, paced by the node's ROS clock (wall or sim time). SI units.
twin:
  ros__parameters:
    case: ""                     # lift YAML ("" = embedded thesis high-rise)
    rate_hz: 100.0               # /twin/rope/modal_state, /twin/car/imu
    slow_rate_hz: 10.0           # /twin/rope/envelope, /twin/rope/frequencies, /twin/rope/markers
    vibration_rate_hz: 256.0      # /twin/car/vibration: car accelerometer on this grid (dense output; >= 256 Hz for ISO 18738-1)
    method: midpoint             # live integrator: exact to "now", never ahead of the inputs (modal runs 0.1 s ahead)
    dt_s: 0.02                   # integrator step
    forecast_method: modal       # forecast integrator (inputs known ahead; 0.1 s steps, faster)
    n_points: 21                 # envelope points per rope section
    input_delay_s: 0.02          # sway delivery allowance: the core runs this + one sway-input period behind the clock
    sway_timeout_s: 1.0          # older sway input: WARN, last sample held
    moving_model: true           # guides-off model of a travelling car (thesis Ch. 5)
    marker_magnify: 10.0         # rope displacement magnification in /twin/rope/markers
    start_ramp_s: -1.0           # fade the sway in over this long at start (< 0: 0 on sim time, 5 s on wall time)
    lag_warn_s: 0.1              # health: WARN when the core lags what its inputs allow by more than this
    lag_error_s: 1.0             # ... ERROR past this (WARN also when the output rate over 5 s < 95 % of rate_hz)
    max_sway_m: 5.0              # a /building/sway/state beyond these bounds (S m, dS/dt m/s, d2S/dt2 m/s^2)
    max_sway_velocity_m_s: 10.0  # is dropped and counted (dropped_sway_above_<name> on /diagnostics)
    max_sway_acc_m_s2: 50.0
    restart: true                # after a solver failure re-initialise (last good state, else rest) once input is fresh
    restart_after_s: 1.0         # ... at the earliest this long after the failure
    max_advance_per_tick_s: 0.25 # wall time: one tick integrates at most this much (never holds the executor)
    resync_after_s: 2.0          # wall time: further behind, restart at the clock from the current state (WARN)
    forecast: true               # forecast every new /drive/plan (spawned worker process)
    forecast_nice: 10            # the forecast worker runs this much nicer (yields a shared core to the 100 Hz tick)
    nice: 0                      # niceness of the twin's thread(s); < 0 (privileged) puts the tick ahead of other work
    energy_check: flag           # live growth sentinel: each step's energy balance, flagged steps WARN (flag | reject | off)
    estimate_wait_s: 3.0         # hold the first forecast this long for building_sway's first estimate
