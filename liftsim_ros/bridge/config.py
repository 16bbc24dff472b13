"""Bridge options as frozen dataclasses, validated on construction.

Every check raises :class:`liftsim_ros.errors.ConfigError` naming the field, the value
and the rule. Nothing here talks to the network: :mod:`liftsim_ros.bridge.session`
turns :class:`SessionOptions` into a ``zenoh.Config``.

Defaults keep traffic on loopback and make every connection explicit:

* ``listen=None`` means ``tcp/127.0.0.1:7447`` for a router, ``tcp/127.0.0.1:0`` (an
  ephemeral loopback port) for a peer and nothing for a client;
* multicast and gossip scouting are off, so a session only talks to the endpoints
  it is given;
* ``loopback_only=True`` rejects any listen/connect endpoint whose host is not a
  loopback address. Set it to ``False`` to join a real network.
"""

from __future__ import annotations

import ipaddress
import math
from dataclasses import dataclass, field
from typing import Literal

from liftsim_ros.bridge.keys import normalize_namespace, validate_chunk, validate_key_expr
from liftsim_ros.errors import ConfigError

Mode = Literal["peer", "client", "router"]
MODES: tuple[str, ...] = ("peer", "client", "router")

#: Zenoh link protocols accepted in endpoints (``<proto>/<address>``).
IP_PROTOCOLS: tuple[str, ...] = ("tcp", "udp", "tls", "quic", "ws")
OTHER_PROTOCOLS: tuple[str, ...] = ("unixsock-stream", "unixpipe", "vsock", "serial")

DEFAULT_ROUTER_PORT = 7447
LOOPBACK_HOSTS: tuple[str, ...] = ("localhost",)


def _parse_host_port(endpoint: str, fld: str) -> tuple[str, int]:
    """Split ``<proto>/<host>:<port>[?meta][#conf]`` into host and port."""
    address = endpoint.split("/", 1)[1]
    address = address.split("#", 1)[0].split("?", 1)[0]
    if address.startswith("["):  # [v6]:port
        host, sep, port_s = address[1:].partition("]:")
    else:
        host, sep, port_s = address.rpartition(":")
    if not sep or not host or not port_s.isdigit():
        raise ConfigError(fld, endpoint, "address must be <host>:<port> (IPv6 as [addr]:port)")
    port = int(port_s)
    if port > 65535:
        raise ConfigError(fld, endpoint, "port must be in 0..65535")
    return host, port


def is_loopback_host(host: str) -> bool:
    """True for ``localhost``, ``127.0.0.0/8`` and ``::1``."""
    if host in LOOPBACK_HOSTS:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def validate_endpoint(endpoint: str, fld: str, *, loopback_only: bool) -> str:
    """Check a Zenoh endpoint string; returns it unchanged."""
    if not isinstance(endpoint, str) or "/" not in endpoint:
        raise ConfigError(fld, endpoint, "endpoint must read <proto>/<address>, e.g. tcp/127.0.0.1:7447")
    proto = endpoint.split("/", 1)[0]
    if proto in IP_PROTOCOLS:
        host, _port = _parse_host_port(endpoint, fld)
        if loopback_only and not is_loopback_host(host):
            raise ConfigError(fld, endpoint, "host must be loopback (127.0.0.1, ::1, localhost) when loopback_only")
    elif proto in OTHER_PROTOCOLS:
        if loopback_only and proto != "unixsock-stream" and proto != "unixpipe":
            raise ConfigError(fld, endpoint, f"protocol {proto!r} leaves the host; loopback_only")
    else:
        raise ConfigError(fld, endpoint, f"protocol must be one of {IP_PROTOCOLS + OTHER_PROTOCOLS}")
    return endpoint


def _check_positive(fld: str, value: float | int | None, *, allow_zero: bool = False) -> None:
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(fld, value, "must be a finite number")
    if value < 0 or (value == 0 and not allow_zero):
        raise ConfigError(fld, value, ">= 0" if allow_zero else "> 0")


@dataclass(frozen=True)
class TlsOptions:
    """TLS material, passed through as Zenoh's ``transport/link/tls/*`` keys (file paths).

    Only ``tls/...`` endpoints use it. ``listen_*`` serve incoming links, ``connect_*``
    are the client certificate for mTLS, ``root_ca_certificate`` verifies the other side.
    """

    root_ca_certificate: str | None = None
    listen_certificate: str | None = None
    listen_private_key: str | None = None
    connect_certificate: str | None = None
    connect_private_key: str | None = None
    enable_mtls: bool = False
    verify_name_on_connect: bool = True

    def __post_init__(self) -> None:
        if (self.listen_certificate is None) != (self.listen_private_key is None):
            raise ConfigError(
                "tls.listen_private_key",
                self.listen_private_key,
                "listen_certificate and listen_private_key go together",
            )
        if (self.connect_certificate is None) != (self.connect_private_key is None):
            raise ConfigError(
                "tls.connect_private_key",
                self.connect_private_key,
                "connect_certificate and connect_private_key go together",
            )
        if self.enable_mtls and self.root_ca_certificate is None:
            raise ConfigError("tls.root_ca_certificate", None, "required when enable_mtls")

    def zenoh_entries(self) -> list[tuple[str, object]]:
        entries: list[tuple[str, object]] = []
        for name in (
            "root_ca_certificate",
            "listen_certificate",
            "listen_private_key",
            "connect_certificate",
            "connect_private_key",
        ):
            value = getattr(self, name)
            if value is not None:
                entries.append((f"transport/link/tls/{name}", value))
        entries.append(("transport/link/tls/enable_mtls", self.enable_mtls))
        entries.append(("transport/link/tls/verify_name_on_connect", self.verify_name_on_connect))
        return entries


@dataclass(frozen=True)
class UsrPwdAuth:
    """User/password authentication, Zenoh's ``transport/auth/usrpwd/*`` keys.

    The side that opens a link presents ``user``/``password``; the side that accepts
    checks them against ``dictionary_file`` (plain text, one ``user:password`` a line).
    A router typically sets only ``dictionary_file``, a client only user and password.
    """

    user: str | None = None
    password: str | None = field(default=None, repr=False)
    dictionary_file: str | None = None

    def __post_init__(self) -> None:
        if (self.user is None) != (self.password is None):
            raise ConfigError("auth.password", "***", "user and password go together")
        if self.user is not None and (not self.user or ":" in self.user):
            raise ConfigError("auth.user", self.user, "non-empty and without ':'")

    def zenoh_entries(self) -> list[tuple[str, object]]:
        entries: list[tuple[str, object]] = []
        if self.user is not None:
            entries.append(("transport/auth/usrpwd/user", self.user))
            entries.append(("transport/auth/usrpwd/password", self.password))
        if self.dictionary_file is not None:
            entries.append(("transport/auth/usrpwd/dictionary_file", self.dictionary_file))
        return entries


@dataclass(frozen=True)
class SessionOptions:
    """How the bridge's Zenoh session joins the fabric.

    ``connect_timeout_ms``/``connect_exit_on_failure`` govern ``zenoh.open``: with the
    defaults (``None``) Zenoh's own mode-dependent values apply (a client fails at once
    when no router answers). ``retry_*`` is the back-off used both for the initial
    connect attempts and for reconnecting after a router goes away; a client always
    reconnects to its ``connect`` endpoints on its own.
    ``lease_ms`` bounds how long a silent (not closed) peer is considered alive.
    ``extra`` is an escape hatch: ``(zenoh_key, json5_text)`` pairs inserted last.
    """

    mode: Mode = "peer"
    listen: tuple[str, ...] | None = None
    connect: tuple[str, ...] = ()
    loopback_only: bool = True
    multicast_scouting: bool = False
    gossip_scouting: bool = False
    scouting_delay_ms: int | None = None
    connect_timeout_ms: int | None = None
    connect_exit_on_failure: bool | None = None
    retry_period_init_ms: int = 1000
    retry_period_max_ms: int = 4000
    retry_period_increase_factor: float = 2.0
    lease_ms: int | None = None
    tls: TlsOptions | None = None
    auth: UsrPwdAuth | None = None
    extra: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError("session.mode", self.mode, f"one of {MODES}")
        if isinstance(self.connect, str) or (self.listen is not None and isinstance(self.listen, str)):
            raise ConfigError("session.listen/connect", self.connect, "a tuple of endpoints")
        for i, ep in enumerate(self.listen_endpoints()):
            validate_endpoint(ep, f"session.listen[{i}]", loopback_only=self.loopback_only)
        for i, ep in enumerate(self.connect):
            validate_endpoint(ep, f"session.connect[{i}]", loopback_only=self.loopback_only)
        if self.mode == "client":
            if not self.connect and not self.multicast_scouting:
                raise ConfigError(
                    "session.connect",
                    self.connect,
                    "a client needs a router endpoint to connect to (scouting is off)",
                )
            if self.listen:
                raise ConfigError("session.listen", self.listen, "a client does not listen")
        if self.connect_timeout_ms is not None and (
            isinstance(self.connect_timeout_ms, bool) or self.connect_timeout_ms < -1
        ):
            raise ConfigError("session.connect_timeout_ms", self.connect_timeout_ms, ">= 0 or -1")
        _check_positive("session.scouting_delay_ms", self.scouting_delay_ms, allow_zero=True)
        _check_positive("session.retry_period_init_ms", self.retry_period_init_ms)
        _check_positive("session.retry_period_max_ms", self.retry_period_max_ms)
        if self.retry_period_max_ms < self.retry_period_init_ms:
            raise ConfigError("session.retry_period_max_ms", self.retry_period_max_ms, ">= retry_period_init_ms")
        _check_positive("session.retry_period_increase_factor", self.retry_period_increase_factor)
        if self.retry_period_increase_factor < 1.0:
            raise ConfigError("session.retry_period_increase_factor", self.retry_period_increase_factor, ">= 1")
        _check_positive("session.lease_ms", self.lease_ms)
        for key, _text in self.extra:
            if not key or key.startswith("/"):
                raise ConfigError("session.extra", key, "zenoh keys look like a/b/c")

    def listen_endpoints(self) -> tuple[str, ...]:
        """The listen endpoints actually used (loopback defaults when ``listen`` is None)."""
        if self.listen is not None:
            return self.listen
        if self.mode == "router":
            return (f"tcp/127.0.0.1:{DEFAULT_ROUTER_PORT}",)
        if self.mode == "peer":
            return ("tcp/127.0.0.1:0",)
        return ()


@dataclass(frozen=True)
class RateRule:
    """Token bucket for keys matched by ``key_expr``: ``rate_hz`` refill, ``burst`` depth."""

    key_expr: str
    rate_hz: float
    burst: int = 1

    def __post_init__(self) -> None:
        validate_key_expr("rate.key_expr", self.key_expr)
        _check_positive("rate.rate_hz", self.rate_hz)
        if isinstance(self.burst, bool) or not isinstance(self.burst, int) or self.burst < 1:
            raise ConfigError("rate.burst", self.burst, "an int >= 1")


def _check_common(prefix: str, allow: tuple[str, ...], max_payload_bytes: int) -> None:
    if isinstance(allow, str):
        raise ConfigError(f"{prefix}.allow", allow, "a tuple of key expressions")
    for i, expr in enumerate(allow):
        validate_key_expr(f"{prefix}.allow[{i}]", expr)
    if isinstance(max_payload_bytes, bool) or not isinstance(max_payload_bytes, int) or (max_payload_bytes < 4):
        raise ConfigError(f"{prefix}.max_payload_bytes", max_payload_bytes, "an int >= 4")


@dataclass(frozen=True)
class EgressOptions:
    """ROS topics out to Zenoh keys.

    ``allow`` lists key expressions a key must match to be published (after the
    namespace is applied). ``rates`` are per-key token buckets (first matching rule);
    ``default_rate`` applies to keys no rule matches (None: unlimited).
    JSON copies for dashboards go to ``<key>/<json_key_suffix>``.
    ``congestion_control`` ``"drop"`` never blocks the twin on a slow link.
    """

    allow: tuple[str, ...] = ("**",)
    max_payload_bytes: int = 1 << 20
    check_cdr_header: bool = True
    rates: tuple[RateRule, ...] = ()
    default_rate: RateRule | None = None
    json_key_suffix: str = "json"
    congestion_control: Literal["drop", "block"] = "drop"
    express: bool = False

    def __post_init__(self) -> None:
        _check_common("egress", self.allow, self.max_payload_bytes)
        validate_chunk("egress.json_key_suffix", self.json_key_suffix)
        if self.congestion_control not in ("drop", "block"):
            raise ConfigError("egress.congestion_control", self.congestion_control, "drop or block")


@dataclass(frozen=True)
class AccelLimits:
    """Bounds on gateway accelerometer JSON samples (see :mod:`.ingress`)."""

    max_json_bytes: int = 1024
    max_abs_accel_m_s2: float = 50.0
    max_frame_id_len: int = 128
    allow_extra_fields: bool = False

    def __post_init__(self) -> None:
        if self.max_json_bytes < 16:
            raise ConfigError("accel.max_json_bytes", self.max_json_bytes, ">= 16")
        _check_positive("accel.max_abs_accel_m_s2", self.max_abs_accel_m_s2)
        if self.max_frame_id_len < 1:
            raise ConfigError("accel.max_frame_id_len", self.max_frame_id_len, ">= 1")


#: the largest magnitude a float field of a forwarded CDR message may have by default
DEFAULT_MAX_ABS_VALUE = 1.0e6


@dataclass(frozen=True)
class ValueBound:
    """Every float field of a CDR message on a key matched by ``key_expr`` must lie in [lo, hi]
    (e.g. a speed-limit key: ``ValueBound("{ns}/cmd/speed_limit", 0.05, 4.0)``)."""

    key_expr: str
    lo: float
    hi: float

    def __post_init__(self) -> None:
        validate_key_expr("value_bound.key_expr", self.key_expr)
        for name in ("lo", "hi"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ConfigError(f"value_bound.{name}", v, "must be a finite number")
        if not self.lo <= self.hi:
            raise ConfigError("value_bound.hi", self.hi, f"must be >= lo = {self.lo}")


@dataclass(frozen=True)
class IngressOptions:
    """Zenoh keys in: allow-list, size limit, rate limits, accelerometer bounds.

    A sample whose key matches none of ``allow`` is dropped and counted even when it
    matches a subscription (subscriptions may use wildcards wider than the allow-list).
    ``rates``: one token bucket per rule, shared by every key its expression matches;
    keys no rule matches get ``default_rate`` with one bucket per ``allow`` entry
    (None: unlimited). A flood spread over many concrete keys draws on one budget.

    Values (see :mod:`.values`): a stamp (accelerometer ``stamp_ns``, a CDR message's
    ``header.stamp``) more than ``future_tolerance_s`` ahead of the wall clock is rejected;
    every float of a deserialised CDR message must be finite and within ``max_abs_value``,
    or within the first of ``value_bounds`` whose key expression matches the key.
    """

    allow: tuple[str, ...] = ("**",)
    max_payload_bytes: int = 1 << 20
    rates: tuple[RateRule, ...] = ()
    default_rate: RateRule | None = None
    accel: AccelLimits = field(default_factory=AccelLimits)
    cdr_representations: tuple[int, ...] = (0x0000, 0x0001)
    future_tolerance_s: float = 0.25  # building_sway's max_future_s: the same edge rule
    max_abs_value: float = DEFAULT_MAX_ABS_VALUE
    value_bounds: tuple[ValueBound, ...] = ()

    def __post_init__(self) -> None:
        _check_common("ingress", self.allow, self.max_payload_bytes)
        _check_positive("ingress.future_tolerance_s", self.future_tolerance_s, allow_zero=True)
        _check_positive("ingress.max_abs_value", self.max_abs_value)
        if isinstance(self.value_bounds, ValueBound) or not all(isinstance(b, ValueBound) for b in self.value_bounds):
            raise ConfigError("ingress.value_bounds", self.value_bounds, "a tuple of ValueBound")
        for rep in self.cdr_representations:
            if not 0 <= rep <= 0xFFFF:
                raise ConfigError("ingress.cdr_representations", rep, "16-bit identifiers")


@dataclass(frozen=True)
class BridgeOptions:
    """One twin's bridge: its session, its key namespace, and both directions."""

    session: SessionOptions = field(default_factory=SessionOptions)
    namespace: str = ""
    egress: EgressOptions = field(default_factory=EgressOptions)
    ingress: IngressOptions = field(default_factory=IngressOptions)

    def __post_init__(self) -> None:
        object.__setattr__(self, "namespace", normalize_namespace(self.namespace, "bridge.namespace"))
