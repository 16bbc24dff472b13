# drive_profile: jerk-limited S-curve drive. SI units; heights from the bottom landing.
drive_profile:
  ros__parameters:
    case: ""                     # lift YAML ("" = embedded thesis high-rise; floor table = installation.floors_m)
    mode: plan                   # plan | live (follow /drive/encoder, no plan)
    start_m: -1.0                # initial car height (< 0: the case's trip start)
    v_max_m_s: 0.0               # drive limits (<= 0: the case's scenario.drive)
    a_max_m_s2: 0.0
    j_max_m_s3: 0.0
    state_rate_hz: 100.0         # /drive/state
    # scripted sequence after start-up: stop heights in m (floors_m overrides the case's floor table;
    # trips_floors picks floor indices when trips is not set). Empty lists cannot be written here.
    trips: [236.0, 0.0]          # bottom -> top -> bottom round trip
    # trips_floors: [12, 0]
    # floors_m: [0.0, 118.0, 236.0]
    dwell_s: 5.0                 # dwell at intermediate stops
    start_delay_s: 2.0           # the sequence starts this long after the first clock reading
    min_speed_limit_m_s: 0.1     # lowest /drive/speed_limit accepted (below: ignored with a WARN); above the rated
                                 # speed a limit is capped to it (WARN); an accepted limit persists until the next
