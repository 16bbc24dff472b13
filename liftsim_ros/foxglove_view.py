"""Live Foxglove view: the twin's topics over the Foxglove WebSocket protocol (official foxglove-sdk).

:class:`FoxgloveView` is middleware-free: it opens a ``foxglove.start_server`` (loopback by
default) on its own :class:`foxglove.Context` and forwards CDR payloads as they arrive, one
channel per topic with message encoding ``cdr`` and a ``ros2msg`` schema built like the
bags' (:func:`liftsim_ros.io.schemas.message_definition`), so Foxglove decodes them exactly
as it decodes our MCAP files. ``/tf_static`` and ``/tf`` are added from ``/drive/state`` and
``/building/sway/state`` (:class:`liftsim_ros.tf.TfTracker`: ``tf2_msgs`` is not on DDS here).
The SDK has no latching, so the last message of every transient-local topic (``/drive/plan``,
``/twin/forecast``, ``/tf_static``) is sent again whenever a client subscribes to it.

The ROS side is :mod:`liftsim_ros.nodes.foxglove_view` (raw subscriptions to the contract's
topics); ``liftsim run --foxglove [PORT]`` and ``liftsim demo --foxglove [PORT]`` add it.

:func:`build_layout` writes the Foxglove layout shipped as ``foxglove/liftsim.json``
(``python -m liftsim_ros.foxglove_view [--case X.yaml] foxglove/liftsim.json``): a 3D panel
following ``hoistway``, envelope plots whose y range ends at the case's wall clearances (the
clearances are in the titles: Foxglove plots draw no constant lines), a frequency-vs-sway plot,
the drive, the diagnostics, and the risk, forecast and ride-quality messages. JointState values are addressed by
index (``.position[3]``); each path's ``label`` is the name at that index, which the tests
check against the message the twin builds.
"""

from __future__ import annotations

import argparse
import json
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from liftsim_ros import contract
from liftsim_ros.errors import ConfigError
from liftsim_ros.tf import TOPIC_TF_STATIC, FrameGeometry, TfTracker

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
LAYOUT_PATH = Path(__file__).resolve().parents[1] / "foxglove" / "liftsim.json"


def contract_topics() -> list[contract.Topic]:
    """Every topic the view serves: the contract's (except /clock) and the TF topics."""
    return [t for t in contract.TOPICS if t.name != "/clock"] + list(contract.TF_TOPICS)


class FoxgloveView:
    """A Foxglove WebSocket server forwarding CDR messages (see the module docstring).

    Args:
        frames: TF frame geometry; None: no /tf.
        host: bind address (loopback by default; "0.0.0.0" serves other machines).
        port: TCP port (0: any free port, see :attr:`port`).
    """

    def __init__(self, frames: FrameGeometry | None, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT):
        from foxglove.websocket import ChannelView, Client, ServerListener

        import foxglove

        self._foxglove = foxglove
        self._ctx = foxglove.Context()
        self._lock = threading.Lock()
        self._channels: dict[str, Any] = {}
        self._latched: dict[str, tuple[bytes, int]] = {}
        self._latched_topics = {t.name for t in contract_topics() if t.qos.durability == "transient_local"}
        self._tf = TfTracker(frames) if frames is not None else None
        self.forwarded = 0
        view = self

        class Listener(ServerListener):
            def on_subscribe(self, client: Client, channel: ChannelView) -> None:
                # resend the latched message off the server's callback thread
                threading.Thread(target=view._resend, args=(channel.topic,), daemon=True).start()

        for t in contract_topics():  # advertise everything now: a layout finds its topics at once
            self._channel(t.name, t.type)
        try:
            self._server = foxglove.start_server(
                name="liftsim_ros", host=host, port=port, context=self._ctx, server_listener=Listener()
            )
        except RuntimeError as exc:  # FoxgloveError: e.g. "Failed to bind port: Address already in use"
            for ch in self._channels.values():
                ch.close()
            raise ConfigError("foxglove port", f"{host}:{port}", f"a free TCP address to serve on ({exc})") from None
        self.host = host
        self.port = int(self._server.port)

    def _channel(self, topic: str, type_name: str) -> Any:
        ch = self._channels.get(topic)
        if ch is None:
            from liftsim_ros.io.schemas import message_definition

            d = message_definition(type_name)
            schema = self._foxglove.Schema(name=type_name, encoding=d.encoding, data=d.text.encode("utf-8"))
            ch = self._foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self._ctx)
            self._channels[topic] = ch
        return ch

    @property
    def topics(self) -> list[str]:
        return list(self._channels)

    @property
    def latched_topics(self) -> list[str]:
        """Topics whose last message is kept and resent to each new subscriber."""
        with self._lock:
            return list(self._latched)

    def _resend(self, topic: str) -> None:
        with self._lock:
            last = self._latched.get(topic)
            if last is not None:
                self._channels[topic].log(last[0], log_time=last[1])

    def log(self, topic: str, type_name: str, data: bytes, log_time_ns: int) -> None:
        """Forward one CDR message (and the TF it implies)."""
        with self._lock:
            self._log(topic, type_name, data, log_time_ns)
            if self._tf is not None:
                for tf_topic, tf_data in self._tf.feed(topic, data):
                    self._log(tf_topic, "tf2_msgs/msg/TFMessage", tf_data, log_time_ns)

    def _log(self, topic: str, type_name: str, data: bytes, log_time_ns: int) -> None:
        self._channel(topic, type_name).log(data, log_time=int(log_time_ns))
        self.forwarded += 1
        if topic in self._latched_topics or topic == TOPIC_TF_STATIC:
            self._latched[topic] = (data, int(log_time_ns))

    def close(self) -> None:
        self._server.stop()
        for ch in self._channels.values():
            ch.close()


# ---------------------------------------------------------------------------
# the layout
# ---------------------------------------------------------------------------


def _names(topic: str, n_modes: int, case: Any = None) -> list[str]:
    """The JointState names the twin puts on ``topic`` with ``n_modes`` rope modes, in order
    (built with the twin's codecs; the twin tabulates 4 car-side and 3 vertical frequencies)."""
    import numpy as np

    from liftsim_ros.io import messages as m

    z = np.zeros((2, 4))
    if topic == "/twin/rope/envelope":
        return list(m.envelope_msg(0, z, z, z, np.zeros(4)).name)
    if topic == "/twin/rope/frequencies":
        return list(m.frequencies_msg(0, np.zeros((2, 4, n_modes)), np.zeros((2, 4)), np.zeros(3)).name)
    if topic == "/twin/risk/impact":  # the contract: the same names in the same order in every message
        clear = case.installation.clearances if case is not None else None
        return [f"{s}/{k}" for s, _ in (clear.items() if clear is not None else []) for k in ("margin_m", "level")]
    if topic == "/building/sway/estimate":
        return list(m.sway_estimate_msg(0, (0.0, 0.0), (0.0, 0.0), True).name)
    raise KeyError(topic)


def _named_path(topic: str, name: str, n_modes: int, field: str = "position", case: Any = None) -> dict[str, Any]:
    return {
        "value": f"{topic}.{field}[{_names(topic, n_modes, case).index(name)}]",
        "enabled": True,
        "timestampMethod": "headerStamp",
        "label": name,
    }


def _risk_topic() -> str:
    """The impact monitor's risk topic of the contract (``/twin/risk/impact`` or ``/twin/risk``)."""
    names = [t.name for t in contract.TOPICS]
    return next((n for n in ("/twin/risk/impact", "/twin/risk") if n in names), names[0])


def _drive_and_margin(config: dict[str, Any]) -> Any:
    if "Plot!margin" not in config:
        return "Plot!drive"
    return {"direction": "column", "first": "Plot!drive", "second": "Plot!margin", "splitPercentage": 50}


def _plot(title: str, paths: Iterable[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    cfg: dict[str, Any] = {
        "title": title,
        "paths": list(paths),
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": True,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
    }
    cfg.update(extra)
    return cfg


def build_layout(case: Any) -> dict[str, Any]:
    """The Foxglove layout for a lift case: clearances in the envelope plots' range and titles,
    JointState indices for the case's ``n_modes`` (regenerate for a run with other ``--modes``)."""
    clear = case.installation.clearances
    n = int(case.scenario.model.n_modes)
    config: dict[str, Any] = {
        "3D!ropes": {
            "followTf": "hoistway",
            "followMode": "follow-none",
            "scene": {"transforms": {"showLabel": True, "axisScale": 2.0}},
            "cameraState": {
                "distance": 320.0,
                "perspective": True,
                "phi": 70.0,
                "thetaOffset": 30.0,
                "target": [0.8, 0.0, 120.0],
                "targetOrientation": [0, 0, 0, 1],
                "fovy": 45.0,
                "near": 0.5,
                "far": 5000.0,
            },
            "topics": {"/twin/rope/markers": {"visible": True}},
            "transforms": {},
            "layers": {
                "grid": {
                    "layerId": "foxglove.Grid",
                    "visible": True,
                    "frameId": "hoistway",
                    "size": 20,
                    "divisions": 20,
                    "position": [0, 0, 0],
                    "rotation": [0, 0, 0],
                }
            },
        },
        "Plot!drive": _plot(
            "drive: car height (m) and speed (m/s)",
            [
                {
                    "value": "/drive/state.points[0].positions[0]",
                    "enabled": True,
                    "timestampMethod": "headerStamp",
                    "label": "height_m",
                },
                {
                    "value": "/drive/state.points[0].velocities[0]",
                    "enabled": True,
                    "timestampMethod": "headerStamp",
                    "label": "velocity_m_s",
                },
            ],
        ),
        "Plot!freq": _plot(
            "rope frequencies vs building sway (Hz)",
            [_named_path("/twin/rope/frequencies", f"{s}/in_plane/f1_hz", n) for s in contract.SECTIONS]
            + [_named_path("/twin/rope/frequencies", "car_side/in_plane/f1_hz", n)]
            + [
                _named_path("/building/sway/estimate", "in_plane/freq_hz", n),
                _named_path("/building/sway/estimate", "out_of_plane/freq_hz", n),
            ],
            minYValue=0.0,
        ),
        "DiagnosticSummary!diag": {
            "topicToRender": "/diagnostics",
            "pinnedIds": [],
            "hardwareIdFilter": "",
            "sortByLevel": True,
        },
        "RawMessages!risk": {
            "topicPath": _risk_topic(),
            "diffEnabled": False,
            "diffMethod": "custom",
            "diffTopicPath": "",
            "showFullMessageForDiff": False,
            "expansion": "all",
        },
        "RawMessages!ride": {
            "topicPath": "/twin/ride_quality",
            "diffEnabled": False,
            "diffMethod": "custom",
            "diffTopicPath": "",
            "showFullMessageForDiff": False,
            "expansion": "all",
        },
        "RawMessages!forecast": {
            "topicPath": "/twin/forecast",
            "diffEnabled": False,
            "diffMethod": "custom",
            "diffTopicPath": "",
            "showFullMessageForDiff": False,
            "expansion": "all",
        },
    }
    if clear is not None and "/twin/risk/impact" in {t.name for t in contract.TOPICS}:
        config["Plot!margin"] = _plot(
            "clearance left per section (m): the impact monitor's margin; 0 = contact",
            [_named_path("/twin/risk/impact", f"{s}/margin_m", n, case=case) for s, _ in clear.items()],
        )
    for plane in contract.PLANES:
        limits = []
        if clear is not None:
            limits = [(s, getattr(c, f"{plane}_m")) for s, c in clear.items()]
        title = f"rope envelope {plane} (m): worst |V - xi| now"
        extra: dict[str, Any] = {"minYValue": 0.0}
        if limits:
            title += "; wall clearances " + ", ".join(f"{s} {v:.2f}" for s, v in limits) + " (plot top = largest)"
            extra["maxYValue"] = max(v for _, v in limits)
        config[f"Plot!env_{plane}"] = _plot(
            title, [_named_path("/twin/rope/envelope", f"{s}/{plane}/worst_m", n) for s in contract.SECTIONS], **extra
        )
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": {
            "direction": "row",
            "first": "3D!ropes",
            "second": {
                "direction": "column",
                "first": {
                    "direction": "row",
                    "first": "Plot!env_in_plane",
                    "second": "Plot!env_out_of_plane",
                    "splitPercentage": 50,
                },
                "second": {
                    "direction": "column",
                    "first": {
                        "direction": "row",
                        "first": "Plot!freq",
                        "second": _drive_and_margin(config),
                        "splitPercentage": 50,
                    },
                    "second": {
                        "direction": "row",
                        "first": "DiagnosticSummary!diag",
                        "second": {
                            "direction": "column",
                            "first": "RawMessages!risk",
                            "second": {
                                "direction": "column",
                                "first": "RawMessages!forecast",
                                "second": "RawMessages!ride",
                            },
                        },
                        "splitPercentage": 60,
                    },
                    "splitPercentage": 50,
                },
                "splitPercentage": 40,
            },
            "splitPercentage": 40,
        },
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m liftsim_ros.foxglove_view", description="write the Foxglove layout")
    p.add_argument("out", nargs="?", default=str(LAYOUT_PATH))
    p.add_argument("--case", default="", help="lift YAML (default: the embedded case)")
    args = p.parse_args(argv)
    from liftsim_ros.physics.config import default_case_path, load_lift_case

    case = load_lift_case(args.case or default_case_path())
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(build_layout(case), indent=2) + "\n", encoding="utf-8")
    print(f"layout: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
