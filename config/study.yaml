# Mitigation study on the thesis high-rise (config/highrise.yaml): one car serving a
# period of passenger traffic through storms, under each sway-operation policy.
# `liftsim study config/study.yaml [--quick]`. SI units; every key carries its unit.
#
# Storms: narrow-band random sway at the building's modal frequencies (in-plane,
# out-of-plane) and damping; its RMS follows the wind speed through the response law
#   sigma = rms_ref_m * (U / ref_wind_m_s) ** exponent
# (exponent ~2 along-wind buffeting, 2.5-3.5 across-wind vortex response). The wind
# history ramps from calm to the peak, holds, decays, with gusts. The building
# frequencies below put the sway on the rope resonances at different car heights
# (see `liftsim frequencies`): at 0.20/0.18 Hz the compensating ropes near 70-90 m and
# 140-165 m, with the full-length suspension rope (car at the lobby, f1 = 0.21 Hz) 5 %
# off; at 0.30/0.25 Hz the thesis crossings at 33-203 m; at 0.15/0.14 Hz the
# compensating ropes near 30 m and 205 m.
kind: study
name: highrise-storms
case: highrise.yaml
duration_s: 1800.0            # each case: 30 min of traffic in the storm
options:
  dt_s: 0.1                   # loop step: car, twin output, impact monitor
  decision_period_s: 1.0      # sway estimate and policy decisions
  n_points: 11                # points per rope section for |V - xi|
traffic:
  - name: interfloor
    period: interfloor
    arrival_rate_per_h: 120.0
    seed: 11
    patience_s: 300.0         # a passenger who waited this long takes the stairs (lost trip)
storms:
  - name: gale_020            # 0.20/0.18 Hz building, peak 30 m/s: along-wind
    freq_hz: [0.20, 0.18]
    damping_ratio: 0.015
    seed: 1
    wind: {calm_m_s: 8.0, peak_m_s: 30.0, ramp_s: 600.0, peak_s: 600.0, decay_s: 600.0, gust_intensity: 0.15}
    response: {ref_wind_m_s: 30.0, rms_ref_m: [0.05, 0.06], exponent: 2.0}
  - name: storm_020           # same building, peak 38 m/s
    freq_hz: [0.20, 0.18]
    damping_ratio: 0.015
    seed: 2
    wind: {calm_m_s: 8.0, peak_m_s: 38.0, ramp_s: 600.0, peak_s: 600.0, decay_s: 600.0, gust_intensity: 0.15}
    response: {ref_wind_m_s: 30.0, rms_ref_m: [0.05, 0.06], exponent: 2.0}
  - name: vortex_030          # stiffer building at the thesis frequencies, across-wind law
    freq_hz: [0.30, 0.25]
    damping_ratio: 0.012
    seed: 3
    wind: {calm_m_s: 8.0, peak_m_s: 34.0, ramp_s: 600.0, peak_s: 600.0, decay_s: 600.0, gust_intensity: 0.12}
    response: {ref_wind_m_s: 30.0, rms_ref_m: [0.03, 0.05], exponent: 3.0}
  - name: flex_015            # more flexible building, 0.15/0.14 Hz
    freq_hz: [0.15, 0.14]
    damping_ratio: 0.01
    seed: 4
    wind: {calm_m_s: 8.0, peak_m_s: 32.0, ramp_s: 600.0, peak_s: 600.0, decay_s: 600.0, gust_intensity: 0.15}
    response: {ref_wind_m_s: 30.0, rms_ref_m: [0.06, 0.07], exponent: 2.5}
policies:
  - name: none
  - name: threshold           # industry practice on the sway level (sqrt(2) x RMS, m)
    params: {slow_m: 0.08, park_m: 0.15, calm_s: 300.0, reduced_speed_m_s: 2.0, park_floor_m: 100.0}
  - name: sway_operation      # the controller prototype on the monitors' levels
  - name: forecast            # every trip forecast with the twin's model under the sway estimate
    params: {required_margin_m: 0.05, speeds_m_s: [4.0, 2.0], tail_s: 10.0,
             parked_horizon_s: 60.0, parked_check_s: 120.0, recheck_s: 60.0}
    grid: {amplitude_factor: [1.0, 1.5]}
  - name: forecast_detuned    # the same, but a short parked margin sends the car to the best of the
    policy: forecast          # floors farthest in frequency from every rope resonance (forecast-checked)
    params: {required_margin_m: 0.05, speeds_m_s: [4.0, 2.0], tail_s: 10.0, amplitude_factor: 1.5,
             parked_horizon_s: 60.0, parked_check_s: 120.0, recheck_s: 60.0,
             park_choice: detuned, max_park_candidates: 3}
quick:                        # --quick: 3 storms x 5 policies, 10 min each, the storm compressed to it
  duration_s: 600.0
  storms: [gale_020, storm_020, vortex_030]
  policies: [none, threshold, sway_operation, "forecast[amplitude_factor=1.5]", forecast_detuned]
