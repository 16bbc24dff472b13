"""Zenoh ingress/egress for the twin, without rclpy: raw CDR bytes and plain values.

Modules: ``config`` (options), ``keys`` (topic <-> key), ``session`` (zenoh.Config),
``egress``, ``ingress``, ``accel`` (gateway JSON schema), ``cdr`` (payload checks),
``ratelimit``, ``stats``, ``twin_bridge`` (session + both directions), ``fleet``
(many twins), ``bench``.
"""

from liftsim_ros.bridge.accel import ImuSample, SampleRejected, parse_accel_json
from liftsim_ros.bridge.cdr import CdrType
from liftsim_ros.bridge.config import (
    AccelLimits,
    BridgeOptions,
    EgressOptions,
    IngressOptions,
    RateRule,
    SessionOptions,
    TlsOptions,
    UsrPwdAuth,
    ValueBound,
)
from liftsim_ros.bridge.egress import Egress
from liftsim_ros.bridge.ingress import CdrMessage, Ingress
from liftsim_ros.bridge.keys import key_to_topic, topic_to_key
from liftsim_ros.bridge.session import SessionOpenError, build_zenoh_config, open_session
from liftsim_ros.bridge.twin_bridge import TwinBridge

__all__ = [
    "AccelLimits",
    "BridgeOptions",
    "CdrMessage",
    "CdrType",
    "Egress",
    "EgressOptions",
    "ImuSample",
    "Ingress",
    "IngressOptions",
    "RateRule",
    "SampleRejected",
    "SessionOpenError",
    "SessionOptions",
    "TlsOptions",
    "TwinBridge",
    "UsrPwdAuth",
    "ValueBound",
    "build_zenoh_config",
    "key_to_topic",
    "open_session",
    "parse_accel_json",
    "topic_to_key",
]
