# zenoh_bridge: the twin's topics out to Zenoh (raw CDR), gateway accelerometers and CDR keys in.
# Run: zenoh_bridge --ros-args --params-file config/zenoh_bridge.yaml
# "{ns}" in a key expression stands for `namespace`. Empty strings in a list are ignored, so
# [""] is an empty list (ROS cannot type `[]`); an empty list takes the default noted.
zenoh_bridge:
  ros__parameters:
    # -- session ------------------------------------------------------------------------
    mode: peer                   # peer | client (client: connect to a zenohd router)
    listen: ["tcp/127.0.0.1:7448"]   # peer: where other sessions connect ([] = an ephemeral loopback port)
    connect: [""]                # endpoints to dial, e.g. ["tcp/127.0.0.1:7447"]; see below
    loopback_only: true          # reject non-loopback endpoints; false to join a real network
    retry_period_init_ms: 1000   # reconnect back-off (Zenoh connect/retry)
    retry_period_max_ms: 4000
    lease_ms: 0                  # link lease (0: Zenoh's default)
    open_retry_s: 1.0            # while zenoh.open fails (no router yet, port taken): retry this often
    namespace: buildings/site/lifts/car   # keys are <namespace>/<topic without the leading slash>
    # -- egress: ROS -> Zenoh ------------------------------------------------------------
    egress_topics:               # "topic" (contract type and QoS) or "topic=pkg/msg/Type"
      - /twin/rope/envelope
      - /twin/rope/frequencies
      - /twin/car/imu
      - /twin/forecast
      - /twin/risk/resonance
      - /twin/risk/impact
      - /diagnostics
      - /building/sway/displacement
      - /drive/state
      - /drive/plan              # transient-local topics (plan, forecast) are cached for late joiners
    egress_json_topics: ["/twin/risk/impact", "/twin/forecast"]   # also as JSON on json/<key> (dashboards)
    json_rate_hz: 1.0            # at most this many JSON copies per topic and second
    egress_allow: ["{ns}/**"]    # a key must match one of these to go out
    egress_rates: [""]           # "key_expr=rate_hz[=burst]", e.g. "{ns}/twin/car/imu=20=5"
    egress_max_payload_bytes: 1048576
    # -- ingress: Zenoh -> ROS -----------------------------------------------------------
    accel_key: "{ns}/sensors/accel/**"   # gateway accelerometer JSON ("" = off)
    accel_topic: /building/sway/accel    # -> sensor_msgs/Imu (building_sway source: live)
    accel_max_abs_m_s2: 50.0
    accel_max_json_bytes: 1024
    ingress_cdr: [""]            # "key_expr=topic=pkg/msg/Type", e.g. "{ns}/cmd/target=/drive/command=std_msgs/msg/Float64"
    ingress_cdr_validate: true   # deserialise each CDR sample before republishing it
    ingress_allow: ["**"]        # a received key must match one of these
    ingress_rates: ["{ns}/sensors/accel/**=200=50"]   # one token bucket per rule, shared by all its keys
    ingress_max_payload_bytes: 1048576
    ingress_future_tolerance_s: 0.25  # a stamp further ahead of this host's clock is rejected ("future")
    ingress_max_abs_value: 1.0e+6     # every float of a deserialised CDR sample: finite and |x| <= this
    ingress_value_bounds: [""]   # "key_expr=lo=hi", e.g. "{ns}/cmd/speed_limit=0.05=4.0"
    # -- TLS (tls/... endpoints) and user/password: Zenoh's own keys, file paths -----------
    tls_root_ca_certificate: ""
    tls_listen_certificate: ""
    tls_listen_private_key: ""
    tls_connect_certificate: ""
    tls_connect_private_key: ""
    tls_enable_mtls: false
    tls_verify_name_on_connect: true
    auth_user: ""
    auth_password_file: ""       # a file holding the password (kept out of the parameters)
    auth_dictionary_file: ""     # listening side: "user:password" lines
