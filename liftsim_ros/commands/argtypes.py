"""argparse ``type=`` callables shared by the ``liftsim`` sub-commands: typed and bounded values.

Each factory returns a callable that turns the command-line string into a value or raises
:class:`argparse.ArgumentTypeError` with the rule, so argparse prints one line and exits 2.
Bounds are part of the interface: they keep every command finite (no ``--heights 1e8``
that runs for hours, no ``--rate 1e9`` that never ends) and reject NaN and infinities.

Example::

    p.add_argument("--speed", type=bounded_float(0.0, 25.0, unit="m/s"), default=0.0)
"""

from __future__ import annotations

import argparse
import math
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

#: the most items a comma-separated list argument takes (stop heights, mode counts)
MAX_LIST_ITEMS = 1000
#: ROS 2 domain ids usable on Linux (the DDS port mapping ends at 232)
DOMAIN_ID_MAX = 232
#: a fully qualified ROS topic name: /tokens of letters, digits and underscores
_TOPIC = re.compile(r"(/[A-Za-z_][A-Za-z0-9_]*)+")


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool, unit: str) -> str:
    u = f" {unit}" if unit else ""
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}{u}"


def bounded_float(
    lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False, unit: str = ""
) -> Callable[[str], float]:
    """A finite float in ``[lo, hi]`` (``lo_open``/``hi_open`` exclude an end)."""
    rule = _interval(lo, hi, lo_open, hi_open, unit)

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number (must be in {rule})") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r}: must be finite, in {rule}")
        below = value <= lo if lo_open else value < lo
        above = value >= hi if hi_open else value > hi
        if below or above:
            raise argparse.ArgumentTypeError(f"{text!r}: must be in {rule}")
        return value

    parse.__name__ = "number"  # argparse names the type in some messages
    return parse


def bounded_int(lo: int, hi: int, *, unit: str = "") -> Callable[[str], int]:
    """A whole number in ``[lo, hi]``; ``12.5``, ``1e3`` and ``abc`` are rejected."""
    rule = _interval(lo, hi, False, False, unit)

    def parse(text: str) -> int:
        s = text.strip()
        if not s.lstrip("+-").isdigit() or len(s) > 20:  # also keeps int() off 10**400-digit strings
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number (must be in {rule})")
        value = int(s)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{text!r}: must be in {rule}")
        return value

    parse.__name__ = "integer"
    return parse


def float_list(
    lo: float, hi: float, *, unit: str = "", max_items: int = MAX_LIST_ITEMS
) -> Callable[[str], list[float]]:
    """Comma-separated finite floats, each in ``[lo, hi]``, at least one, at most ``max_items``."""
    item = bounded_float(lo, hi, unit=unit)

    def parse(text: str) -> list[float]:
        parts = [p.strip() for p in text.split(",") if p.strip()]
        if not parts:
            raise argparse.ArgumentTypeError(f"{text!r}: give at least one number, comma-separated")
        if len(parts) > max_items:
            raise argparse.ArgumentTypeError(f"{len(parts)} items: at most {max_items}")
        return [item(p) for p in parts]

    parse.__name__ = "list"
    return parse


def int_list(lo: int, hi: int, *, max_items: int = 16) -> Callable[[str], list[int]]:
    """Comma-separated whole numbers, each in ``[lo, hi]``, at least one, at most ``max_items``."""
    item = bounded_int(lo, hi)

    def parse(text: str) -> list[int]:
        parts = [p.strip() for p in text.split(",") if p.strip()]
        if not parts:
            raise argparse.ArgumentTypeError(f"{text!r}: give at least one whole number, comma-separated")
        if len(parts) > max_items:
            raise argparse.ArgumentTypeError(f"{len(parts)} items: at most {max_items}")
        return [item(p) for p in parts]

    parse.__name__ = "list"
    return parse


def _nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def new_path(text: str) -> str:
    """A file or directory to create: it must not exist, and its nearest existing ancestor
    must be a directory we may write (so ``--out /proc/x`` fails before any work is done)."""
    if not text or "\x00" in text:
        raise argparse.ArgumentTypeError(f"{text!r}: must be a non-empty path")
    path = Path(text)
    if path.exists():
        raise argparse.ArgumentTypeError(f"{text}: already exists (nothing is overwritten; choose a new path)")
    return _check_parent_writable(text, path)


def output_file(text: str) -> str:
    """A file to write (may exist; it is replaced); its directory must be writable. ``''`` is kept."""
    if text == "":
        return text
    if "\x00" in text:
        raise argparse.ArgumentTypeError(f"{text!r}: not a path")
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a directory, give a file name")
    return _check_parent_writable(text, path)


def _check_parent_writable(text: str, path: Path) -> str:
    base = _nearest_existing(path.parent)
    if not base.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: {base} is not a directory")
    if not os.access(base, os.W_OK | os.X_OK) or _is_pseudo_fs(base):
        raise argparse.ArgumentTypeError(f"{text}: cannot create anything under {base} (not writable)")
    return text


def _is_pseudo_fs(path: Path) -> bool:
    """/proc and /sys refuse new files even for root, whatever os.access says."""
    parts = path.resolve().parts
    return len(parts) > 1 and parts[1] in ("proc", "sys")


def existing_dir(text: str) -> str:
    """A directory that must exist."""
    if not text or "\x00" in text or not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"{text}: no such directory")
    return text


def output_dir(text: str) -> str:
    """A directory to write into: an existing writable directory, or one that can be created."""
    if not text or "\x00" in text:
        raise argparse.ArgumentTypeError(f"{text!r}: must be a non-empty path")
    path = Path(text)
    if path.exists():
        if not path.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: exists and is not a directory")
        if not os.access(path, os.W_OK | os.X_OK) or _is_pseudo_fs(path):
            raise argparse.ArgumentTypeError(f"{text}: not writable")
        return text
    return _check_parent_writable(text, path)


def topic_name(text: str) -> str:
    """A fully qualified ROS topic name such as ``/drive/state``."""
    if len(text) > 256 or not _TOPIC.fullmatch(text):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a fully qualified topic name like /drive/state")
    return text


def existing_path(text: str) -> str:
    """A file or directory that must exist (a bag, a config)."""
    if not text or "\x00" in text:
        raise argparse.ArgumentTypeError(f"{text!r}: must be a non-empty path")
    if not Path(text).exists():
        raise argparse.ArgumentTypeError(f"{text}: no such file or directory")
    return text


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (and exit status 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

