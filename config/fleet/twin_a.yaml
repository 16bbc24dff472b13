# Twin a of the fleet: building "a", car "1", a client of the zenohd router on 127.0.0.1:7447.
# The node runs in the ROS namespace /site_a/lift_1 (the key below), on its own ROS_DOMAIN_ID:
#   ROS_DOMAIN_ID=11 zenoh_bridge --ros-args -r __ns:=/site_a/lift_1 \
#       --params-file config/fleet/twin_a.yaml
# Its keys are buildings/a/lifts/1/<topic>; it may publish nowhere else (egress_allow).
/site_a/lift_1/zenoh_bridge:
  ros__parameters:
    mode: client
    connect: ["tcp/127.0.0.1:7447"]        # the router (see zenohd.json5)
    retry_period_init_ms: 200              # quick reconnect after a router restart
    retry_period_max_ms: 1000
    open_retry_s: 1.0                      # started before the router: keep trying (ERROR on /diagnostics)
    namespace: buildings/a/lifts/1
    egress_allow: ["{ns}/**"]
    egress_json_topics: ["/twin/risk/impact", "/twin/risk/resonance"]
    json_rate_hz: 1.0
    # the building's roof gateway, shared by every car of building a
    accel_key: "buildings/a/sensors/accel/**"
    ingress_allow: ["buildings/a/**"]     # nothing from other buildings, whatever a subscription matches
    ingress_rates: ["buildings/a/sensors/accel/**=200=50"]
    # TLS instead of tcp (connect: ["tls/localhost:7447"]), Zenoh's transport/link/tls keys:
    tls_root_ca_certificate: ""            # e.g. /etc/liftsim/fleet/ca.pem
    # user/password (router: transport/auth/usrpwd/dictionary_file):
    auth_user: ""                          # e.g. twin_a
    auth_password_file: ""                 # e.g. /etc/liftsim/fleet/twin_a.password
