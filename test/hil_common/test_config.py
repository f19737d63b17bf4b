"""hil_common.config: YAML 1.2 scalars, file:line errors, budgets against hostile input, base files."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil_common.config import MAX_NODES, MAX_TEXT_BYTES, Ctx, Doc, Fields, load_with_base
from hil_common.errors import HilError


class MyError(HilError):
    pass


def test_yaml_12_scalars_off_stays_a_string_and_1e_5_is_a_float():
    d = Doc("mode: off\nx: 1e-5\ny: yes\nz: true\nn: 10\n", "<t>").data
    assert d == {"mode": "off", "x": 1e-5, "y": "yes", "z": True, "n": 10}


def test_errors_are_the_callers_type_and_name_file_line_and_field():
    doc = Doc("a: 1\nb:\n  c: -3\n", "f.yaml", MyError)
    ctx = Ctx(doc.marks, "f.yaml", MyError)
    with pytest.raises(MyError, match=r"^f.yaml:3: field 'b.c': -3 out of range; allowed: \[0, 5\]$") as exc:
        Fields(ctx, doc.data["b"], ("b",)).num("c", None, lo=0, hi=5)
    assert exc.value.field == "b.c"
    with pytest.raises(MyError, match=r"f.yaml:3: field 'b.c': unknown key 'c'; allowed: d"):
        Fields(ctx, doc.data).map("b", ("d",))
    with pytest.raises(MyError, match=r"x.yaml:2: field 'a': duplicate key"):
        Doc("a: 1\na: 2\n", "x.yaml", MyError)


def test_an_alias_bomb_is_refused_quickly_and_names_the_budget():
    bomb = 'a: &a ["x","x","x","x","x","x","x","x","x","x"]\n'
    for prev, cur in zip("abcdefgh", "bcdefghi", strict=True):
        bomb += f"{cur}: &{cur} [" + ",".join([f"*{prev}"] * 10) + "]\n"
    with pytest.raises(MyError, match=rf"more than {MAX_NODES} values \(aliases expanded\)"):
        Doc(bomb, "<yaml_text>", MyError)  # 10^9 values if expanded
    small = 'a: &a [1, 2]\nb: [*a, *a]\n'  # aliases within the budget are fine
    assert Doc(small, "<t>", MyError).data == {"a": [1, 2], "b": [[1, 2], [1, 2]]}


def test_control_characters_and_oversize_text_are_one_line_errors():
    with pytest.raises(MyError, match=r"^<t>: not valid YAML: "):
        Doc("a: \x07b\n", "<t>", MyError)
    with pytest.raises(MyError, match=rf"at most {MAX_TEXT_BYTES} are read"):
        Doc("a: " + "x" * (MAX_TEXT_BYTES + 1), "<t>", MyError)


def test_base_files_merge_key_by_key_and_stay_inside_the_roots(tmp_path: Path):
    (tmp_path / "base.yaml").write_text("name: base\nx: 1\ny: 2\n")
    data, marks, _ = load_with_base("base: base.yaml\ny: 3\n", str(tmp_path / "c.yaml"), tmp_path,
                                    default_dir=None, error=MyError)
    assert data == {"x": 1, "y": 3}
    assert marks[("x",)] == (str(tmp_path / "base.yaml"), 2)
    sub = tmp_path / "sub"
    sub.mkdir()
    with pytest.raises(MyError, match="not inside the allowed directories"):
        load_with_base("base: ../base.yaml\n", "<t>", sub, default_dir=None, error=MyError, roots=[sub])
