"""Moved: the codecs are in :mod:`liftsim_ros.io` (one module per topic family), gathered by
:mod:`liftsim_ros.io.messages`. This name stays for code not yet updated; import
``from liftsim_ros.io import messages as m`` instead."""

from liftsim_ros.io.messages import *  # noqa: F403
from liftsim_ros.io.messages import __all__  # noqa: F401
