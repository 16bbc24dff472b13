"""Build a ``zenoh.Config`` from :class:`SessionOptions` and open the session.

Zenoh configuration keys written (all verified against eclipse-zenoh 1.10 Python;
Zenoh itself rejects unknown keys, which :func:`build_zenoh_config` reports as a
:class:`ConfigError`):

==========================================  ===============================================
key                                          from
==========================================  ===============================================
``mode``                                     ``mode``
``listen/endpoints``                         ``listen_endpoints()`` (loopback defaults)
``connect/endpoints``                        ``connect``
``scouting/multicast/enabled``               ``multicast_scouting`` (default false)
``scouting/gossip/enabled``                  ``gossip_scouting`` (default false)
``scouting/delay``                           ``scouting_delay_ms`` (0 when scouting is off)
``connect/timeout_ms``                       ``connect_timeout_ms`` (-1 = wait forever)
``connect/exit_on_failure``                  ``connect_exit_on_failure``
``connect/retry/period_init_ms``             ``retry_period_init_ms``
``connect/retry/period_max_ms``              ``retry_period_max_ms``
``connect/retry/period_increase_factor``     ``retry_period_increase_factor``
``transport/link/tx/lease``                  ``lease_ms``
``transport/link/tls/root_ca_certificate``   ``tls.root_ca_certificate``
``transport/link/tls/listen_certificate``    ``tls.listen_certificate``
``transport/link/tls/listen_private_key``    ``tls.listen_private_key``
``transport/link/tls/connect_certificate``   ``tls.connect_certificate``
``transport/link/tls/connect_private_key``   ``tls.connect_private_key``
``transport/link/tls/enable_mtls``           ``tls.enable_mtls``
``transport/link/tls/verify_name_on_connect``  ``tls.verify_name_on_connect``
``transport/auth/usrpwd/user``               ``auth.user``
``transport/auth/usrpwd/password``           ``auth.password``
``transport/auth/usrpwd/dictionary_file``    ``auth.dictionary_file``
==========================================  ===============================================

A client that loses its router keeps retrying its ``connect`` endpoints with the
``connect/retry`` back-off and resumes on its own; declared publishers and
subscribers survive, nothing needs reconfiguring.
"""

from __future__ import annotations

import json

import zenoh

from liftsim_ros.bridge.config import SessionOptions
from liftsim_ros.bridge.keys import zenoh_error_text
from liftsim_ros.errors import ConfigError, LiftsimError


class SessionOpenError(LiftsimError, ConnectionError):
    """``zenoh.open`` failed (no router reachable, port taken, bad credentials ...)."""


def config_entries(opts: SessionOptions) -> list[tuple[str, object]]:
    """The ``(zenoh_key, value)`` pairs :func:`build_zenoh_config` inserts, in order."""
    entries: list[tuple[str, object]] = [
        ("mode", opts.mode),
        ("listen/endpoints", list(opts.listen_endpoints())),
        ("connect/endpoints", list(opts.connect)),
        ("scouting/multicast/enabled", opts.multicast_scouting),
        ("scouting/gossip/enabled", opts.gossip_scouting),
        # the egress's AdvancedPublisher caches (latched topics, zenoh-bridge-ros2dds history) need timestamps
        ("timestamping/enabled", True),
    ]
    delay = opts.scouting_delay_ms
    if delay is None and not opts.multicast_scouting:
        delay = 0  # nothing to wait for: endpoints are explicit
    if delay is not None:
        entries.append(("scouting/delay", delay))
    if opts.connect_timeout_ms is not None:
        entries.append(("connect/timeout_ms", opts.connect_timeout_ms))
    if opts.connect_exit_on_failure is not None:
        entries.append(("connect/exit_on_failure", opts.connect_exit_on_failure))
    entries.append(
        (
            "connect/retry",
            {
                "period_init_ms": opts.retry_period_init_ms,
                "period_max_ms": opts.retry_period_max_ms,
                "period_increase_factor": opts.retry_period_increase_factor,
            },
        )
    )
    if opts.lease_ms is not None:
        entries.append(("transport/link/tx/lease", opts.lease_ms))
    if opts.tls is not None:
        entries.extend(opts.tls.zenoh_entries())
    if opts.auth is not None:
        entries.extend(opts.auth.zenoh_entries())
    return entries


def build_zenoh_config(opts: SessionOptions) -> zenoh.Config:
    """A fresh ``zenoh.Config`` (Zenoh defaults + the entries above + ``opts.extra``)."""
    config = zenoh.Config()
    for key, value in config_entries(opts):
        _insert(config, key, json.dumps(value))
    for key, text in opts.extra:
        _insert(config, key, text)
    return config


def _insert(config: zenoh.Config, key: str, json5: str) -> None:
    try:
        config.insert_json5(key, json5)
    except zenoh.ZError as exc:
        if "password" in key:  # zenoh echoes the value: keep secrets out of logs
            raise ConfigError(key, "***", "rejected by zenoh (value not shown)") from None
        raise ConfigError(key, json5, f"rejected by zenoh: {zenoh_error_text(exc)}") from None


def open_session(opts: SessionOptions) -> zenoh.Session:
    """Open a Zenoh session; :class:`SessionOpenError` names the endpoints on failure."""
    config = build_zenoh_config(opts)
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        raise SessionOpenError(
            f"zenoh.open failed (mode={opts.mode}, listen={list(opts.listen_endpoints())}, "
            f"connect={list(opts.connect)}): {zenoh_error_text(exc)}"
        ) from None
