"""Mitigation studies: lift traffic through storms, sway-operation policies compared (issue 13).

- :mod:`.storms`: storm sway (narrow-band random at the building's modes, amplitude from a
  wind-speed history through a configurable response law) and storms from recordings;
- :mod:`.traffic`: passenger calls for a period of the day and a one-car collective control;
- :mod:`.policies`: ``none``, ``threshold``, ``sway_operation``, ``forecast`` behind one interface;
- :mod:`.case`: one storm x policy case simulated with the twin (trips planned by the drive
  planner, judged by the rope model and the impact monitor);
- :mod:`.metrics`: the per-case figures; :mod:`.runner`: the grid on Dask;
- :mod:`.gym_api`: a gym-style ``reset()/step(action)`` environment for external controllers.

Nothing here imports rclpy.
"""
