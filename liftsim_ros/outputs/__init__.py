"""What the twin and the monitors publish, computed without a middleware.

- :mod:`~liftsim_ros.outputs.twin`: the twin's messages from a core snapshot, its health,
  forecast requests and input adapters;
- :mod:`~liftsim_ros.outputs.monitors`: the resonance, impact, ride-quality and
  sway-operation monitors as message-in, message-out stations.

The nodes (:mod:`liftsim_ros.nodes`) and the batch runner (:mod:`liftsim_ros.batch.runner`)
both use these, so live and batch bags have the same topics and content.
"""
