# foxglove_view: the twin's topics served to Foxglove over its WebSocket protocol (foxglove-sdk).
#   foxglove_view --ros-args --params-file config/foxglove_view.yaml
# Then in Foxglove: Open connection -> ws://127.0.0.1:8765, and import foxglove/liftsim.json.
foxglove_view:
  ros__parameters:
    host: 127.0.0.1               # bind address: loopback only; 0.0.0.0 serves other machines
    port: 8765                    # TCP port (0: any free port, printed at start)
    tf: true                      # serve /tf_static and /tf computed from /drive/state and /building/sway/state
    case: ""                      # lift YAML the frames' heights come from ("" = embedded thesis high-rise)
