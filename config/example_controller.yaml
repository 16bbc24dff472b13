# example_controller: a minimal external controller for the gated lock-step graph
# (`liftsim run --controller example_controller`; see liftsim_ros/nodes/controller_gate.py).
example_controller:
  ros__parameters:
    rated_speed_m_s: 4.0          # speed limit while calm
    reduced_speed_m_s: 2.0        # speed limit at risk
    slow_amplitude_m: 0.05        # sway estimate amplitude (larger plane) at which it slows
    slow_margin_m: 0.1            # ... or a /twin/risk/impact margin at or below this
    park_amplitude_m: 0.0         # > 0: send the car to park_floor_m once at this amplitude
    park_floor_m: 100.0
