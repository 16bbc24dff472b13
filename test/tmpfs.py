"""A small real tmpfs for the disk-full tests (root only; the test is skipped where mount fails)."""

from __future__ import annotations

import subprocess
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest


@contextmanager
def mounted_tmpfs(parent: Path, size: str, lazy_umount: bool = False) -> Iterator[Path]:
    """A tmpfs of ``size`` (mount's syntax, e.g. ``512k``) under ``parent``, unmounted on exit."""
    mnt = parent / f"tiny-{uuid.uuid4().hex[:8]}"
    mnt.mkdir()
    try:
        r = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mnt)], capture_output=True, timeout=10
        )
    except (OSError, subprocess.TimeoutExpired):
        pytest.skip("cannot run mount")
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.decode(errors='replace').strip()})")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", *(["-l"] if lazy_umount else []), str(mnt)], capture_output=True, timeout=10)
