"""numba cache of the kernel group (jit.py): every kernel is stamped with the contents of every kernel file,
so an edit of the controller or of a layout constant cannot leave a stale compiled loop behind."""

from __future__ import annotations

import shutil
from pathlib import Path

from hil_dynamics.models import control, core, environment, guidance, integrator, jit


def _locator(dispatcher: object) -> object:
    return dispatcher._cache._impl.locator  # type: ignore[attr-defined]  # numba's per-function cache


def test_every_kernel_of_the_group_carries_the_group_stamp() -> None:
    here = Path(core.__file__).resolve().parent
    stamp = jit.group_stamp(here)
    kernels = [integrator.run, integrator.observe, core.deriv, core.atmosphere, control.controller,
               guidance.mission_update, environment.isa_kernel, environment.gravity_kernel]
    for k in kernels:
        loc = _locator(k)
        assert isinstance(loc, jit._GroupStampMixin), k
        assert loc.get_source_stamp() == stamp  # type: ignore[attr-defined]
    assert [s.split(":")[0] for s in stamp] == list(jit.GROUP_FILES)


def test_the_stamp_changes_with_any_file_of_the_group(tmp_path: Path) -> None:
    here = Path(core.__file__).resolve().parent
    for name in jit.GROUP_FILES:
        shutil.copy(here / name, tmp_path / name)
    before = jit.group_stamp(tmp_path)
    assert before == jit.group_stamp(here)  # contents, not paths or times
    for name in ("control.py", "core.py", "environment.py"):
        path = tmp_path / name
        text = path.read_text()
        path.write_text(text + "\n# edited\n")
        after = jit.group_stamp(tmp_path)
        assert after != before, name
        path.write_text(text)
        assert jit.group_stamp(tmp_path) == before


def test_functions_outside_the_group_keep_numba_s_own_locator(tmp_path: Path) -> None:
    other = tmp_path / "core.py"  # same name, other directory
    other.write_text("def f():\n    return 1\n")
    ns: dict[str, object] = {}
    exec(compile(other.read_text(), str(other), "exec"), ns)
    assert jit._GroupInTreeLocator.from_function(ns["f"], str(other)) is None
    assert jit._GroupInTreeLocator.from_function(ns["f"], str(Path(core.__file__).parent / "sim.py")) is None
