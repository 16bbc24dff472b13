"""CDR serialisation of rclpy message objects, for the bag writer and reader.

:func:`serialize` encodes a message exactly as a DDS subscription receives it (plain CDR,
little endian, header ``00 01 00 00``, alignment relative to the end of the header, zero
padding, no trailing bytes), walking the rosidl introspection data of the message class
(``SLOT_TYPES``). It does not use rclpy's ``serialize_message``: that returns Fast-CDR's
*size estimate* as the buffer length, 4 bytes too long per empty float64 sequence (with
uninitialised padding), which strict readers such as rosbags reject ("CDR message size
mismatch"). :func:`encode_into` appends a message at any offset of a buffer, so messages
whose Python class is not installed (``tf2_msgs/msg/TFMessage``, see :mod:`liftsim_ros.tf`)
can be composed from installed ones.

This is the only module of :mod:`liftsim_ros.io` that imports rclpy (lazily, on first use),
so the writer and reader stay usable without a ROS middleware. ``AMENT_PREFIX_PATH`` is
defaulted to ``sys.prefix`` first, which is where the ROS wheels install their share files.
"""

from __future__ import annotations

import array
import importlib
import os
import struct
import sys
from collections.abc import Iterable, Iterator
from typing import Any

from liftsim_ros.errors import BagError
from liftsim_ros.io.reader import BagMessage
from liftsim_ros.io.schemas import split_type_name


def _prepare_ros_environment() -> None:
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)


def message_class(type_name: str) -> type[Any]:
    """The rclpy message class for ``pkg/msg/Type``.

    Raises:
        BagError: the name is malformed or no such class is importable.
    """
    pkg, ns, name = split_type_name(type_name)
    _prepare_ros_environment()
    try:
        cls = getattr(importlib.import_module(f"{pkg}.{ns}"), name)
    except (ImportError, AttributeError) as exc:
        raise BagError(f"type_name = {type_name!r}: no Python message class {pkg}.{ns}.{name} ({exc})") from None
    if not isinstance(cls, type):
        raise BagError(f"type_name = {type_name!r}: {pkg}.{ns}.{name} is not a class")
    return cls


def type_name_of(message: Any) -> str:
    """``pkg/msg/Type`` of an rclpy message object (from its class's module path)."""
    cls = type(message)
    parts = cls.__module__.split(".")
    if len(parts) < 2:
        raise BagError(f"message = {cls.__name__}: not a generated ROS message class")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


#: encapsulation header of plain CDR, little endian (what ROS 2 writes)
CDR_LE_HEADER = b"\x00\x01\x00\x00"
HEADER_BYTES = len(CDR_LE_HEADER)
_U32 = struct.Struct("<I")
#: rosidl BasicType name → (struct code, size in bytes); alignment = size (at most 8)
_BASIC: dict[str, tuple[str, int]] = {
    "boolean": ("?", 1), "octet": ("B", 1), "char": ("B", 1), "uint8": ("B", 1), "int8": ("b", 1),
    "int16": ("h", 2), "uint16": ("H", 2), "int32": ("i", 4), "uint32": ("I", 4),
    "int64": ("q", 8), "uint64": ("Q", 8), "float": ("f", 4), "double": ("d", 8),
}  # fmt: skip


def _align(buf: bytearray, size: int) -> None:
    pad = -(len(buf) - HEADER_BYTES) % min(size, 8)
    if pad:
        buf.extend(b"\x00" * pad)


def _basic_bytes(value: Any) -> int:
    if isinstance(value, bytes):  # rclpy's octet / char scalars
        return value[0]
    if isinstance(value, str):
        return ord(value)
    return value


def encode_string(buf: bytearray, value: str) -> None:
    """Append a CDR string (uint32 length with the NUL, UTF-8 bytes, NUL), aligned to 4."""
    raw = value.encode("utf-8")
    pad = -(len(buf) - HEADER_BYTES) % 4
    buf.extend(b"\x00" * pad + _U32.pack(len(raw) + 1) + raw + b"\x00")


def align(buf: bytearray, size: int) -> None:
    """Zero-pad ``buf`` so the next ``size``-byte primitive is aligned (CDR, from the header's end)."""
    _align(buf, size)


def _encode_basic_array(buf: bytearray, typename: str, values: Any) -> None:
    code, size = _BASIC[typename]
    n = len(values)
    if n == 0:
        return
    _align(buf, size)
    if code in "Bb" and isinstance(values, (bytes, bytearray)):
        buf.extend(values)
    elif isinstance(values, array.array) and values.itemsize == size and values.typecode.lower() != "u":
        buf.extend(values.tobytes() if sys.byteorder == "little" else struct.pack(f"<{n}{code}", *values))
    elif hasattr(values, "dtype") and hasattr(values, "tobytes"):  # numpy (rclpy's fixed-size arrays)
        import numpy as np

        buf.extend(np.ascontiguousarray(values, dtype=np.dtype(code).newbyteorder("<")).tobytes())
    else:
        buf.extend(struct.pack(f"<{n}{code}", *(_basic_bytes(v) for v in values)))


def _encode_value(buf: bytearray, slot: Any, value: Any) -> None:
    """Generic path (any field type), used for what the compiled plans do not cover."""
    kind = type(slot).__name__
    if kind == "BasicType":
        code, size = _BASIC.get(slot.typename, ("", 0))
        if not size:
            raise BagError(f"CDR: basic type {slot.typename!r} is not supported")
        _align(buf, size)
        buf.extend(struct.pack("<" + code, _basic_bytes(value)))
    elif kind in ("UnboundedString", "BoundedString"):
        encode_string(buf, value)
    elif kind == "NamespacedType":
        encode_into(buf, value)
    elif kind in ("UnboundedSequence", "BoundedSequence", "Array"):
        if kind != "Array":
            _align(buf, 4)
            buf.extend(struct.pack("<I", len(value)))
        inner = slot.value_type
        if type(inner).__name__ == "BasicType" and inner.typename in _BASIC:
            _encode_basic_array(buf, inner.typename, value)
        else:
            for item in value:
                _encode_value(buf, inner, item)
    else:
        raise BagError(f"CDR: field type {kind} is not supported")


# A message class's encoding plan, compiled once: runs of same-type scalars packed with one
# struct call, strings, nested messages, sequences of scalars, and sequences of "flat" nested
# messages (only scalars of one type, e.g. geometry_msgs/Point) packed with one call.
_RUN, _STRING, _NESTED, _SEQ_BASIC, _SEQ_STRING, _SEQ_NESTED, _GENERIC = range(7)
_PLANS: dict[type, list[tuple[Any, ...]]] = {}


def _plan(cls: type) -> list[tuple[Any, ...]]:
    plan = _PLANS.get(cls)
    if plan is not None:
        return plan
    try:
        slots, types = cls.__slots__, cls.SLOT_TYPES  # type: ignore[attr-defined]
    except AttributeError:
        raise BagError(f"message = {cls.__name__}: not a generated ROS message class") from None
    ops: list[tuple[Any, ...]] = []
    for name, slot in zip([s for s in slots if s != "_check_fields"], types, strict=True):
        kind = type(slot).__name__
        if kind == "BasicType" and slot.typename in _BASIC and slot.typename not in ("octet", "char"):
            code, size = _BASIC[slot.typename]
            if ops and ops[-1][0] == _RUN and ops[-1][2] == code:
                ops[-1] = (_RUN, (*ops[-1][1], name), code, size)
            else:
                ops.append((_RUN, (name,), code, size))
        elif kind in ("UnboundedString", "BoundedString"):
            ops.append((_STRING, name))
        elif kind == "NamespacedType":
            ops.append((_NESTED, name))
        elif kind in ("UnboundedSequence", "BoundedSequence", "Array"):
            counted = kind != "Array"
            inner = slot.value_type
            inner_kind = type(inner).__name__
            if inner_kind == "BasicType" and inner.typename in _BASIC:
                ops.append((_SEQ_BASIC, name, counted, inner.typename))
            elif inner_kind in ("UnboundedString", "BoundedString"):
                ops.append((_SEQ_STRING, name, counted))
            elif inner_kind == "NamespacedType":
                ops.append((_SEQ_NESTED, name, counted, inner))
            else:
                ops.append((_GENERIC, name, slot))
        else:
            ops.append((_GENERIC, name, slot))
    # finalise runs: precompiled structs
    plan = [(_RUN, op[1], struct.Struct(f"<{len(op[1])}{op[2]}"), op[3]) if op[0] == _RUN else op for op in ops]
    _PLANS[cls] = plan
    return plan


def _flat(cls: type) -> tuple[tuple[str, ...], str, int] | None:
    """(fields, struct code, size) when a message is one run of same-type scalars (e.g. Point)."""
    plan = _plan(cls)
    if len(plan) == 1 and plan[0][0] == _RUN:
        _, names, st, size = plan[0]
        return names, st.format[-1], size
    return None


def encode_into(buf: bytearray, message: Any) -> None:
    """Append the CDR encoding of an rclpy message to ``buf``, which starts with the 4-byte
    encapsulation header (alignment counts from the end of the header)."""
    for op in _plan(type(message)):
        kind = op[0]
        if kind == _RUN:
            _, names, st, size = op
            _align(buf, size)
            buf.extend(st.pack(*[getattr(message, n) for n in names]))
        elif kind == _STRING:
            encode_string(buf, getattr(message, op[1]))
        elif kind == _NESTED:
            encode_into(buf, getattr(message, op[1]))
        elif kind == _SEQ_BASIC:
            values = getattr(message, op[1])
            if op[2]:
                _align(buf, 4)
                buf.extend(_U32.pack(len(values)))
            _encode_basic_array(buf, op[3], values)
        elif kind == _SEQ_STRING:
            strings = getattr(message, op[1])
            if op[2]:
                _align(buf, 4)
                buf.extend(_U32.pack(len(strings)))
            for text in strings:
                encode_string(buf, text)
        elif kind == _SEQ_NESTED:
            items = getattr(message, op[1])
            if op[2]:
                _align(buf, 4)
                buf.extend(_U32.pack(len(items)))
            if not items:
                continue
            flat = _flat(type(items[0]))
            if flat is not None and all(type(x) is type(items[0]) for x in items):
                names, code, size = flat
                _align(buf, size)
                buf.extend(struct.pack(f"<{len(items) * len(names)}{code}",
                                       *[getattr(x, n) for x in items for n in names]))  # fmt: skip
            else:
                for item in items:
                    encode_into(buf, item)
        else:
            _encode_value(buf, op[2], getattr(message, op[1]))


def serialize(message: Any) -> bytes:
    """CDR bytes (with encapsulation header) of an rclpy message, byte for byte what a DDS
    subscription receives: its exact serialized size, zero padding (see the module docstring)."""
    buf = bytearray(CDR_LE_HEADER)
    encode_into(buf, message)
    if len(buf) == HEADER_BYTES:  # an empty structure: rosidl gives it one uint8 member
        buf.append(0)
    return bytes(buf)


def deserialize(data: bytes, type_name: str) -> Any:
    """An rclpy message object from CDR bytes.

    Raises:
        BagError: the type is unknown or the bytes do not decode as that type.
    """
    cls = message_class(type_name)
    from rclpy.serialization import deserialize_message

    try:
        return deserialize_message(data, cls)
    except Exception as exc:  # rclpy raises its own exception types from C
        raise BagError(f"data ({len(data)} bytes) does not deserialize as {type_name!r} ({exc})") from None


def deserialize_messages(messages: Iterable[BagMessage]) -> Iterator[tuple[BagMessage, Any]]:
    """Each bag message paired with its rclpy message object."""
    for item in messages:
        yield item, deserialize(item.data, item.type_name)
