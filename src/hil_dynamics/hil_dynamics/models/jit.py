"""numba settings shared by the kernel modules of hil_dynamics.models (environment, core, guidance,
control, integrator).

- ``NO_NRT``: the keyword that compiles a kernel without numba's reference counting. Every helper
  the step loop calls allocates nothing, and each array argument would otherwise cost an atomic
  incref + decref per call (perf put ~55 % of a quadrotor step in those atomics). Only the kernels
  that allocate (``integrator.run`` / ``observe``, ``core.schedule_offset`` with ``np.interp``, the
  array loops of ``environment``) keep the NRT. ``_nrt`` is numba's internal flag, passed by keyword
  so the stubs type-check.
- One cache stamp for the group. numba's on-disk cache (``cache=True``) checks only the source file
  of the kernel itself, but a cached kernel holds the compiled code of every kernel it calls and
  the values of the constants it reads from other modules: ``integrator.run`` calls the controller
  in ``control.py``, which reads the layout constants of ``core.py``. So a kernel of this group is
  stamped with the contents of every file of the group (``group_stamp``): an edit of any of them
  recompiles them all on the next import instead of loading stale code. ``install()`` puts the
  locators doing that in front of numba's; each kernel module calls it before its first
  ``@njit(cache=True)`` (numba picks the locator when the decorator runs). This uses numba's cache
  locator classes (``numba.core.caching``, numba pinned in requirements/python.txt); a test checks
  the kernels get the group stamp.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path
from typing import Any

from numba.core import caching

__all__ = ["GROUP_FILES", "NO_NRT", "group_stamp", "install"]

NO_NRT: dict[str, Any] = {"_nrt": False}

# the kernel modules of hil_dynamics.models whose compiled code depends on each other
GROUP_FILES = ("environment.py", "core.py", "guidance.py", "control.py", "integrator.py")
_GROUP_DIR = Path(__file__).resolve().parent


@lru_cache(maxsize=64)
def _file_digest(path: str, mtime_ns: int, size: int) -> str:
    # keyed on mtime and size too, so a file changed while the process runs is hashed again
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def group_stamp(directory: str | os.PathLike[str], names: tuple[str, ...] = GROUP_FILES) -> tuple[str, ...]:
    """The cache stamp of a kernel of the group in ``directory``: the sha256 of every group file there
    (a missing file counts as empty)."""
    out = []
    for name in names:
        p = Path(directory) / name
        try:
            st = p.stat()
        except FileNotFoundError:
            out.append(f"{name}:missing")
            continue
        out.append(f"{name}:{_file_digest(str(p), st.st_mtime_ns, st.st_size)}")
    return tuple(out)


def _in_group(py_file: str) -> bool:
    p = Path(py_file).resolve()
    return p.parent == _GROUP_DIR and p.name in GROUP_FILES


class _GroupStampMixin:
    """A numba cache locator for the group's kernels: numba's own placement, the group's stamp."""

    _py_file: str

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not _in_group(py_file):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]

    def get_source_stamp(self) -> tuple[str, ...]:
        return group_stamp(Path(self._py_file).resolve().parent)


class _GroupUserProvidedLocator(_GroupStampMixin, caching.UserProvidedCacheLocator):
    pass


class _GroupInTreeLocator(_GroupStampMixin, caching.InTreeCacheLocator):
    pass


class _GroupUserWideLocator(_GroupStampMixin, caching.UserWideCacheLocator):
    pass


_LOCATORS = (_GroupUserProvidedLocator, _GroupInTreeLocator, _GroupUserWideLocator)


def install() -> None:
    """Put the group's locators first in numba's list (idempotent); other functions are not affected."""
    classes = caching.CacheImpl._locator_classes
    if classes[: len(_LOCATORS)] != list(_LOCATORS):
        for cls in _LOCATORS:
            if cls in classes:
                classes.remove(cls)
        classes[:0] = list(_LOCATORS)
