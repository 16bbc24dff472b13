"""The batch path: the twin faster than real time, written to (and re-run from) bags.

- :mod:`~liftsim_ros.batch.runner`: :class:`~liftsim_ros.batch.runner.TwinOutputs` (the twin
  node's publishing logic without a middleware), :func:`~liftsim_ros.batch.runner.simulate`
  and :func:`~liftsim_ros.batch.runner.resimulate`;
  :mod:`~liftsim_ros.batch.vertical` the seed-001 vertical n:1 model over one trip.
- :mod:`~liftsim_ros.batch.bagio`: contract topics into a :class:`~liftsim_ros.io.BagWriter`,
  recorded inputs out of a bag.
- :mod:`~liftsim_ros.batch.report`: plots and a summary table from a bag.
- :mod:`~liftsim_ros.batch.progress`: a progress bar on stderr.

Nothing here imports rclpy's executor; the message packages are imported (through
:mod:`liftsim_ros.io.messages`) by the runner and the bag helpers.
"""
