# resonance_monitor: primary / parametric / 2:1 autoparametric resonance risk (docs/model.md §7).
# Bands are relative distances from the condition, as fractions of the sway frequency.
resonance_monitor:
  ros__parameters:
    case: ""                    # lift YAML for the planned-crossing prediction ("" = embedded high-rise)
    warn_band: 0.10             # WARN within 10 % of a condition
    error_band: 0.03            # ERROR within 3 %
    warn_exit_band: 0.12        # hysteresis: WARN is left beyond 12 % ...
    error_exit_band: 0.04       # ... ERROR beyond 4 %
    min_dwell_s: 2.0            # a level is held at least this long before it drops
    min_sway_amplitude_m: 0.01  # below this the building is not swaying (no excitation)
    kinds: [primary, parametric, autoparametric]
    include_car_side: true      # also check the coupled car-side frequencies (car_side/<plane>)
    publish_rate_hz: 1.0
    publish_on_input: false   # true: publish /diagnostics after every input (low latency, chatty)
    stale_after_s: 3.0          # no frequencies for this long: STALE
    sway_stale_after_s: 5.0     # an older sway estimate counts as no sway
    replan_tolerance: 0.02      # recompute planned crossings when the sway frequency moves by > 2 %
