"""Keeps numba's on-disk cache of the compiled kernel consistent with the kernel's sources.

numba keys a cached function by its own source file's timestamp only. The compiled steps
(:mod:`.kernel_steps`) link in helpers of :mod:`.kernel` and :mod:`.kernel_linalg` and are compiled
against the physics table's declared types (:mod:`.kernel_table`), and the step loop
(:mod:`.kernel_loop`) links the frames and declares the step's signature, so after an edit of
``kernel.py`` a cached step would still run the old helpers, silently. :func:`purge_if_sources_changed` hashes every
``kernel*.py`` of this package and, when the hash differs from the one stamped beside the
cache, deletes the cached kernel entries there (they recompile on first use) and stamps the
new hash. A fresh clone has no cache, so it only writes the stamp.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

STAMP_NAME = "liftsim_kernel_sources.sha256"
_done: set[str] = set()


#: LLVM optimisation level the kernel compiles at (numba's ``NUMBA_OPT``, whose default is 3). Level 1
#: compiled the kernel in 55 s against 90-105 s at level 3, and the speed trip ran as fast (627x against
#: 632x real time at N = 4, 264x against 270x at N = 8, 08:32 UTC); an explicit ``NUMBA_OPT`` is kept.
KERNEL_OPT_LEVEL = 1


def set_opt_level() -> int:
    """Compile at :data:`KERNEL_OPT_LEVEL` unless ``NUMBA_OPT`` is set; the level in force. Called when the
    kernel is imported, before anything compiles (numba reads the level for each compilation)."""
    import numba
    from numba.core.config import _OptLevel

    config = numba.config  # (its settings are set at run time: the type checker sees none)
    if "NUMBA_OPT" not in os.environ:
        config.OPT = _OptLevel(KERNEL_OPT_LEVEL)  # type: ignore[attr-defined]
    return int(config.OPT)  # type: ignore[attr-defined]


def sources_digest(package_dir: Path) -> str:
    """SHA-256 over the names and bytes of the package's ``kernel*.py`` files, in name order, and the
    optimisation level (code cached at another level is recompiled too)."""
    import numba

    h = hashlib.sha256()
    h.update(f"opt={int(numba.config.OPT)};".encode())  # type: ignore[attr-defined]
    for path in sorted(package_dir.glob("kernel*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def purge_if_sources_changed(cache_dir: str | Path, package_dir: Path) -> int:
    """Delete the cached ``kernel*`` entries in ``cache_dir`` if the sources changed since the stamp.

    Returns the number of files removed (0 when the stamp matches). Once per process and
    directory; an unwritable cache directory is left alone (numba then caches elsewhere or
    not at all).
    """
    cache = Path(cache_dir)
    if str(cache) in _done:
        return 0
    _done.add(str(cache))
    digest = sources_digest(package_dir)
    stamp = cache / STAMP_NAME
    try:
        if stamp.read_text().strip() == digest:
            return 0
    except OSError:
        pass
    removed = 0
    try:
        for entry in list(cache.glob("kernel*.nbi")) + list(cache.glob("kernel*.nbc")):
            try:
                entry.unlink()
                removed += 1
            except FileNotFoundError:  # another process purged it first
                pass
        cache.mkdir(parents=True, exist_ok=True)
        tmp = stamp.with_suffix(f".{digest[:8]}.tmp")
        tmp.write_text(digest + "\n")
        tmp.replace(stamp)
    except OSError:
        pass
    return removed
