# policy: any study policy (liftsim_ros/study/policies.py) live on the graph. It builds the
# policy's observation from the contract topics, asks it once a second (update) and on each
# /lift/trip_request (approve_trip), and acts on /drive/speed_limit and /drive/command.
# SI units. `liftsim run --policy NAME` starts it.
policy:
  ros__parameters:
    case: ""                      # lift YAML: floors, drive, clearances ("" = embedded high-rise)
    policy: none                  # none | threshold | sway_operation | forecast
    policy_params: ""             # YAML mapping, as a study file's params, e.g. "{slow_m: 0.08, park_m: 0.15}"
    decision_rate_hz: 1.0         # policy.update rate (not used when gated)
    gated: false                  # true: decide on each /controller/step and answer /controller/answer
    use_modal_state: false        # true: the forecast starts from /twin/rope/modal_state (else from rest)
    window_s: 60.0                # sway RMS window over /building/sway/state (the study's estimator window)
    at_floor_m: 0.05              # the car is at a target this close
    start_timeout_s: 10.0         # a commanded trip the drive has not started after this is dropped (WARN)
    # requests: [236.0, 0.0]      # scripted trip requests (m), one after another (unset: none;
                                  # empty lists cannot be written here)
    request_dwell_s: 5.0          # idle time at a stop before the next scripted request
    request_start_delay_s: 1.0    # the first scripted request after this
