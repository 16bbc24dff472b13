"""The compiled kernel's disk cache is purged when any kernel source changes (numba alone keys a
cached function by its own file, so a cached step loop would keep an edited assembly's old code)."""

from __future__ import annotations

import os
from pathlib import Path

from liftsim_ros.physics import kernel, kernel_cache


def _touch(d: Path, *names: str) -> None:
    for n in names:
        (d / n).write_bytes(b"x")


def test_purge_follows_the_sources(tmp_path: Path, monkeypatch: object) -> None:
    src, cache = tmp_path / "src", tmp_path / "cache"
    src.mkdir()
    cache.mkdir()
    (src / "kernel.py").write_text("a = 1\n")
    (src / "kernel_loop.py").write_text("b = 2\n")
    (src / "other.py").write_text("c = 3\n")
    _touch(cache, "kernel.rhs-642.py311.nbi", "kernel.rhs-642.py311.1.nbc", "kernel_loop.f-1.py311.nbi", "sway.g.nbi")

    def purge() -> int:
        kernel_cache._done.clear()  # once per process: a new "process" each time here
        return kernel_cache.purge_if_sources_changed(cache, src)

    assert purge() == 3  # no stamp yet: every kernel entry goes, others stay
    assert sorted(p.name for p in cache.iterdir()) == [kernel_cache.STAMP_NAME, "sway.g.nbi"]
    _touch(cache, "kernel.rhs-642.py311.nbi")
    assert purge() == 0  # same sources: the cache is kept
    (src / "other.py").write_text("c = 4\n")
    assert purge() == 0  # not a kernel source
    (src / "kernel_loop.py").write_text("b = 3\n")  # an inlined callee's file changed
    assert purge() == 1
    assert not (cache / "kernel.rhs-642.py311.nbi").exists()


def test_the_kernel_stamps_its_cache() -> None:
    path = Path(kernel.rhs._cache._cache_path)
    stamp = path / kernel_cache.STAMP_NAME
    if os.access(path, os.W_OK):  # unwritable cache directories are left alone
        assert stamp.read_text().strip() == kernel_cache.sources_digest(Path(kernel.__file__).parent)


def test_the_digest_follows_the_optimisation_level(tmp_path: Path, monkeypatch: object) -> None:
    """Code cached at another LLVM optimisation level is not kept (the kernel compiles at level 1 unless
    NUMBA_OPT says otherwise)."""
    import numba
    from numba.core.config import _OptLevel

    (tmp_path / "kernel.py").write_text("a = 1\n")
    here = kernel_cache.sources_digest(tmp_path)
    assert int(numba.config.OPT) == (int(os.environ["NUMBA_OPT"]) if "NUMBA_OPT" in os.environ else 1)
    monkeypatch.setattr(numba.config, "OPT", _OptLevel(3))  # type: ignore[attr-defined]
    assert kernel_cache.sources_digest(tmp_path) != here
