# ride_quality_monitor: ISO 18738-1 figures of every trip from /twin/car/imu and /drive/state.
ride_quality_monitor:
  ros__parameters:
    gravity_m_s2: 9.81            # subtracted from the IMU's vertical specific force
    start_speed_m_s: 0.02         # a trip starts above this speed ...
    stop_speed_m_s: 0.005         # ... and ends after rest_s at or below this one
    rest_s: 1.0
    pre_s: 2.0                    # samples kept before the start (filter settling)
    max_trip_s: 900.0
    min_analysis_rate_hz: 250.0   # slower IMU records are up-sampled (polyphase) above this
    max_gap_s: 0.5                # a larger IMU gap spoils the trip's figures
    constant_speed_fraction: 0.95
    accel_region_fraction: 0.5
    window_margin_s: 1.0
    lowpass_order: 2
    # diagnostic limits on max peak-to-peak (project choices, not ISO acceptance values)
    warn_lateral_pk_pk_m_s2: 0.15
    error_lateral_pk_pk_m_s2: 0.30
    warn_vertical_pk_pk_m_s2: 0.20
    error_vertical_pk_pk_m_s2: 0.40
    publish_rate_hz: 1.0
    imu_topic: /twin/car/vibration  # the twin's 256 Hz car vibration (/twin/car/imu at 100 Hz is up-sampled)
