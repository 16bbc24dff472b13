"""Message definitions and type hashes for MCAP schemas, built from installed interface files.

The schema text follows rosbag2's ``LocalMessageDefinitionSource``: the root type's ``.msg``
file exactly as installed (comments kept), then, depth first, each dependency not yet
written, in sorted name order, each introduced by ``\\n`` + 80 ``=`` + ``\\nMSG: pkg/Type\\n``.
Dependencies are found with rosbag2's regular expression, so a field type without a package
(``Vector3``) is taken from the package of the file that names it. If no ``.msg`` exists the
``.idl`` files are used instead (encoding ``ros2idl``), as rosbag2 does.

Interfaces the ROS wheels do not provide (``tf2_msgs/msg/TFMessage``) are vendored in
``liftsim_ros/data/interfaces/share/<pkg>/msg/``, searched after every install prefix, so an
installed ``tf2_msgs`` takes precedence.

The type hash is REP-2016's ``RIHS01_`` sha256 over the type description that rosidl installs
beside each interface (``share/<pkg>/msg/<Type>.json``), recomputed here from that
description rather than trusted from the file.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
from collections.abc import Iterable, Sequence
from copy import deepcopy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from liftsim_ros.errors import BagError

SEPARATOR = "=" * 80
#: rosbag2's MSG_FIELD_TYPE_REGEX: the type at the start of every field line
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
#: rosbag2's IDL_FIELD_TYPE_REGEX: ``#include <pkg/msg/Type.idl>``
_IDL_INCLUDE = re.compile(r"(?:^|\n)#include\s+(?:\"|<)([a-zA-Z0-9_/]+)\.idl(?:\"|>)")
_PRIMITIVES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8",
        "int16", "uint16", "int32", "uint32", "int64", "uint64", "string",
    }
)  # fmt: skip
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
_MAX_DEPTH = 50
RIHS01_PREFIX = "RIHS01_"


class DefinitionNotFoundError(BagError):
    """No interface file for a type exists under any search prefix."""


@dataclass(frozen=True)
class MessageDefinition:
    """A schema for an MCAP channel: ``encoding`` is ``ros2msg`` or ``ros2idl``."""

    type_name: str
    encoding: str
    text: str


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` → ``(pkg, "msg", Type)``.

    Raises:
        BagError: the name is not of either form.
    """
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise BagError(f"type_name = {type_name!r}: must be 'pkg/msg/Type' (or 'pkg/Type')")
    pkg, ns, name = match.groups()
    return pkg, ns or "msg", name


def canonical_type_name(type_name: str) -> str:
    """``pkg/Type`` → ``pkg/msg/Type``; a full name is returned unchanged."""
    pkg, ns, name = split_type_name(type_name)
    return f"{pkg}/{ns}/{name}"


#: vendored interface files (``share/tf2_msgs/msg/TFMessage.msg`` and its type description)
VENDORED_PREFIX = Path(__file__).resolve().parents[1] / "data" / "interfaces"


def default_prefixes() -> tuple[Path, ...]:
    """Install prefixes searched for ``share/<pkg>/...``: ``AMENT_PREFIX_PATH``, then sys.prefix,
    then the package's vendored interfaces (:data:`VENDORED_PREFIX`)."""
    raw = os.environ.get("AMENT_PREFIX_PATH", "")
    found = [Path(p) for p in raw.split(os.pathsep) if p]
    for extra in (Path(sys.prefix), VENDORED_PREFIX):
        if extra not in found:
            found.append(extra)
    return tuple(found)


def _interface_file(type_name: str, ext: str, prefixes: Sequence[Path]) -> tuple[Path | None, list[Path]]:
    pkg, ns, name = split_type_name(type_name)
    tried = []
    for prefix in prefixes:
        path = prefix / "share" / pkg / ns / f"{name}{ext}"
        tried.append(path)
        if path.is_file():
            return path, tried
    return None, tried


def _dependencies(text: str, fmt: str, package: str) -> list[str]:
    deps: set[str] = set()
    if fmt == "msg":
        for match in _MSG_FIELD_TYPE.finditer(text):
            dep = match.group(1)
            if dep in _PRIMITIVES:
                continue
            deps.add(dep if "/" in dep else f"{package}/{dep}")
    else:
        deps.update(m.group(1) for m in _IDL_INCLUDE.finditer(text))
    return sorted(deps)


def message_definition(type_name: str, prefixes: Sequence[Path] | None = None) -> MessageDefinition:
    """The full schema text of ``type_name`` with every nested type, as rosbag2 records it.

    Args:
        type_name: ``pkg/msg/Type``.
        prefixes: install prefixes to search; default :func:`default_prefixes`.

    Raises:
        DefinitionNotFoundError: neither ``.msg`` nor ``.idl`` exists for a type; the message
            names the type and the paths tried.
    """
    search = tuple(prefixes) if prefixes is not None else default_prefixes()
    root = canonical_type_name(type_name)
    try:
        return MessageDefinition(root, "ros2msg", _full_text(root, "msg", search))
    except DefinitionNotFoundError as msg_error:
        try:
            text = _full_text(root, "idl", search)
        except DefinitionNotFoundError:
            raise msg_error from None
        return MessageDefinition(root, "ros2idl", f"{SEPARATOR}\nIDL: {root}\n{text}")


def _full_text(root: str, fmt: str, prefixes: Sequence[Path]) -> str:
    header = "MSG" if fmt == "msg" else "IDL"
    seen: set[str] = set()
    cache: dict[str, str] = {}

    def load(name: str) -> str:
        if name not in cache:
            path, tried = _interface_file(name, f".{fmt}", prefixes)
            if path is None:
                raise DefinitionNotFoundError(
                    f"type_name = {name!r}: no .{fmt} file found; tried " + ", ".join(str(p) for p in tried)
                )
            cache[name] = path.read_bytes().decode("utf-8")
        return cache[name]

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f"type_name = {root!r}: nesting deeper than {_MAX_DEPTH} levels")
        text = load(name)
        result = text
        for dep in _dependencies(text, fmt, split_type_name(name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += f"\n{SEPARATOR}\n{header}: {dep}\n" + append(dep, depth - 1)
        return result

    return append(root, _MAX_DEPTH)


def definition_types(definition: MessageDefinition) -> list[str]:
    """The type names in the order their sections appear (root first), from ``MSG:`` headers."""
    names = [definition.type_name]
    for line in definition.text.split("\n"):
        if line.startswith(("MSG: ", "IDL: ")) and line[5:] != definition.type_name:
            names.append(line[5:])
    return names


def type_description_hash(type_name: str, prefixes: Sequence[Path] | None = None) -> str:
    """REP-2016 ``RIHS01_<sha256>`` of ``type_name``, or ``""`` if no type description is installed.

    Computed like ``rosidl_generator_type_description.calculate_type_hash``: the JSON type
    description with every field's ``default_value`` removed, dumped with ``", "``/``": "``
    separators and sorted-as-written keys, hashed with sha256.
    """
    search = tuple(prefixes) if prefixes is not None else default_prefixes()
    path, _ = _interface_file(canonical_type_name(type_name), ".json", search)
    if path is None:
        return ""
    try:
        description = json.loads(path.read_text("utf-8"))["type_description_msg"]
    except (ValueError, KeyError) as exc:
        raise BagError(f"{path}: not a rosidl type description ({exc!r})") from None
    return hash_type_description(description)


def hash_type_description(description: dict[str, Any]) -> str:
    """``RIHS01_`` hash of a ``{type_description, referenced_type_descriptions}`` mapping."""
    hashable = deepcopy(description)
    sections: Iterable[dict[str, Any]] = [
        hashable["type_description"],
        *hashable["referenced_type_descriptions"],
    ]
    for section in sections:
        for fld in section["fields"]:
            fld.pop("default_value", None)
    text = json.dumps(
        hashable,
        skipkeys=False,
        ensure_ascii=True,
        check_circular=True,
        allow_nan=False,
        indent=None,
        separators=(", ", ": "),
        sort_keys=False,
    )
    return RIHS01_PREFIX + hashlib.sha256(text.encode("utf-8")).hexdigest()


def installed_type_hash(type_name: str, prefixes: Sequence[Path] | None = None) -> str:
    """The hash rosidl wrote into the installed ``.json`` (``type_hashes``), or ``""``."""
    search = tuple(prefixes) if prefixes is not None else default_prefixes()
    name = canonical_type_name(type_name)
    path, _ = _interface_file(name, ".json", search)
    if path is None:
        return ""
    for entry in json.loads(path.read_text("utf-8")).get("type_hashes", []):
        if entry.get("type_name") == name:
            return str(entry.get("hash_string", ""))
    return ""
