"""One twin's bridge: a Zenoh session with an :class:`Egress` and an :class:`Ingress`.

This is the object the ``zenoh_bridge`` node wraps::

    with TwinBridge(BridgeOptions(session=..., namespace="buildings/a/lifts/1")) as bridge:
        bridge.egress.publish_cdr("/building/sway/displacement", raw_cdr)
        bridge.ingress.subscribe_accel("buildings/a/sensors/accel/*", on_sample)
        diagnostics = bridge.stats()
"""

from __future__ import annotations

import logging
import time
from typing import Any

import zenoh

from liftsim_ros.bridge.config import BridgeOptions
from liftsim_ros.bridge.egress import Egress
from liftsim_ros.bridge.ingress import Ingress
from liftsim_ros.bridge.liveliness import Liveliness
from liftsim_ros.bridge.ratelimit import Clock
from liftsim_ros.bridge.session import open_session

_log = logging.getLogger(__name__)


class TwinBridge:
    """Opens its own session unless one is given (then it is not closed by :meth:`close`)."""

    def __init__(
        self,
        options: BridgeOptions | None = None,
        *,
        session: zenoh.Session | None = None,
        clock: Clock = time.monotonic,
    ):
        self.options = options or BridgeOptions()
        self._owns_session = session is None
        self.session = session if session is not None else open_session(self.options.session)
        self.egress = Egress(self.session, self.options.egress, self.options.namespace, clock)
        self.ingress = Ingress(self.session, self.options.ingress, clock)
        #: zenoh-bridge-ros2dds liveliness tokens of the routes this bridge announces
        self.liveliness = Liveliness(self.session)
        self._closed = False

    @property
    def namespace(self) -> str:
        return self.options.namespace

    def connected_routers(self) -> int:
        """How many routers the session currently has a link to (0 while reconnecting)."""
        return len(self.session.info.routers_zid())

    def stats(self) -> dict[str, Any]:
        return {
            "namespace": self.namespace,
            "mode": self.options.session.mode,
            "routers": self.connected_routers() if not self._closed else 0,
            "egress": self.egress.stats(),
            "ingress": self.ingress.stats(),
        }

    def close(self) -> None:
        """Undeclare everything and close the session it opened; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self.liveliness.close()
        self.ingress.close()
        self.egress.close()
        if self._owns_session:
            try:
                self.session.close()
            except zenoh.ZError as exc:  # e.g. "close operation timed out": nothing to retry
                _log.warning("zenoh session close failed: %s", exc)

    def __enter__(self) -> TwinBridge:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
