"""hil_common.config: YAML 1.2 scalars, file:line errors, budgets against hostile input, base files."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil_common.config import MAX_NODES, MAX_TEXT_BYTES, Ctx, Doc, Fields, load_with_base, resolve_config_file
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



def test_a_base_must_be_a_yaml_file_within_the_text_budget(tmp_path: Path):
    (tmp_path / "notes.txt").write_text("x: 1\n")
    with pytest.raises(MyError, match=r"^c.yaml:1: field 'base': .*notes.txt' is not a YAML file; "
                                      r"allowed: names ending in .yaml, .yml$"):
        load_with_base("base: notes.txt\n", "c.yaml", tmp_path, default_dir=None, error=MyError)
    big = tmp_path / "big.yml"
    big.write_bytes(b"x: 1\n" + b"#" * MAX_TEXT_BYTES)
    with pytest.raises(MyError, match=rf"field 'base': .*big.yml' is larger than {MAX_TEXT_BYTES} bytes$"):
        load_with_base("base: big.yml\n", "c.yaml", tmp_path, default_dir=None, error=MyError)
    (tmp_path / "ok.yml").write_text("x: 1\n")
    assert load_with_base("base: ok.yml\n", "c.yaml", tmp_path, default_dir=None, error=MyError)[0] == {"x": 1}

def _fields(text: str) -> Fields:
    doc = Doc(text, "f.yaml", MyError)
    return Fields(Ctx(doc.marks, "f.yaml", MyError), doc.data)


def test_vec_reads_n_finite_numbers_and_names_the_bad_element_and_its_line():
    f = _fields("a: [1, 2.5, -3]\nb:\n  - 1\n  - x\n  - 3\nc: [1, 2]\n")
    assert f.vec("a", 3, None) == (1.0, 2.5, -3.0)
    assert f.vec("missing", 2, (0, 1)) == (0.0, 1.0)
    with pytest.raises(MyError, match=r"^f.yaml:4: field 'b\[1\]': must be a number, got 'x'$") as exc:
        f.vec("b", 3, None)
    assert exc.value.field == "b[1]"
    with pytest.raises(MyError, match=r"^f.yaml:6: field 'c': must be a list of 3 numbers, got \[1, 2\]$"):
        f.vec("c", 3, None)
    with pytest.raises(MyError, match=r"field 'a\[2\]': -3 out of range; allowed: \[0, inf\]"):
        f.vec("a", 3, None, lo=0.0)
    with pytest.raises(MyError, match=r"field 'missing': required \(a list of 3 numbers\)"):
        f.vec("missing", 3, None)


def test_int_bool_and_choice_take_yaml_12_values_only():
    f = _fields("n: 3\nm: 3.0\nh: 3.5\nt: true\ny: yes\nk: ekf\nnull_k: null\n")
    assert f.int("n", None) == 3 and f.int("m", None) == 3 and f.int("absent", 7) == 7
    with pytest.raises(MyError, match=r"f.yaml:3: field 'h': must be a whole number, got 3.5"):
        f.int("h", None)
    with pytest.raises(MyError, match=r"field 'n': 3 out of range; allowed: \[4, inf\]"):
        f.int("n", None, lo=4)
    assert f.bool("t", None) is True and f.bool("absent", False) is False
    with pytest.raises(MyError, match=r"f.yaml:5: field 'y': must be true or false, got 'yes'"):
        f.bool("y", None)  # YAML 1.2: yes is a string
    assert f.choice("k", None, ("wls", "ekf")) == "ekf" and f.choice("null_k", "wls", ("wls", "ekf")) == "wls"
    with pytest.raises(MyError, match=r"field 'absent': required; allowed: wls, ekf$"):
        f.choice("absent", None, ("wls", "ekf"))
    with pytest.raises(MyError, match=r"f.yaml:6: field 'k': unknown value 'ekf'; allowed: wls, ukf$"):
        f.choice("k", None, ("wls", "ukf"))


def test_sub_seq_and_at_walk_nested_mappings_and_lists_with_their_lines():
    f = _fields("m:\n  a: 1\n  b: 2\nitems:\n  - {x: 1}\n  - 5\nempty: []\n")
    m = f.sub("m", ("a", "b"))
    assert m.num("a", None) == 1.0 and m.path == ("m",) and not m.has("c")
    assert f.sub("absent").d == {}  # absent or null: an empty mapping
    with pytest.raises(MyError, match=r"^f.yaml:3: field 'm.b': unknown key 'b'; allowed: a$"):
        f.sub("m", ("a",))
    items = f.seq("items", what="points")
    assert Fields.at(f.ctx, items[0], ("items", 0), ("x",)).num("x", None) == 1.0
    with pytest.raises(MyError, match=r"^f.yaml:6: field 'items\[1\]': must be a mapping with keys x, got int$"):
        Fields.at(f.ctx, items[1], ("items", 1), ("x",))
    with pytest.raises(MyError, match=r"f.yaml:7: field 'empty': must not be empty \(a list of points\)"):
        f.seq("empty", what="points", min_len=1)
    with pytest.raises(MyError, match=r"field 'items': at most 1 points, got 2"):
        f.seq("items", what="points", max_len=1)
    with pytest.raises(MyError, match=r"field 'absent': required \(a list of points\)"):
        f.seq("absent", what="points")
    assert f.seq("absent", ()) == []


def test_an_error_about_the_whole_document_names_no_empty_field():
    doc = Doc("- 1\n", "f.yaml", MyError)
    with pytest.raises(MyError, match=r"^f.yaml:1: a vehicle file must be a mapping$"):
        raise Ctx(doc.marks, "f.yaml", MyError).fail((), "a vehicle file must be a mapping")


def test_resolve_config_file_is_the_one_name_to_file_rule(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    lib = tmp_path / "lib"
    (lib / "modes").mkdir(parents=True)
    (lib / "modes" / "a.yaml").write_text("x: 1\n")
    (lib / "b.yml").write_text("x: 1\n")
    (lib / "big.yaml").write_text("x" * 100)
    (tmp_path / "here.yaml").write_text("x: 1\n")
    (tmp_path / "out.yaml").write_text("x: 1\n")
    monkeypatch.chdir(tmp_path)

    def fail(msg: str) -> MyError:
        return MyError(f"F: {msg}")

    r = dict(fail=fail, default_dir=lib, add_suffix=".yaml")
    assert resolve_config_file("modes/a", **r) == lib / "modes" / "a.yaml"  # a library name, suffix added
    assert resolve_config_file(lib / "b.yml", **r) == lib / "b.yml"  # absolute: as given
    assert resolve_config_file("here.yaml", here_first=True, **r) == Path("here.yaml")  # the working directory
    with pytest.raises(MyError, match=r"^F: campaign 'here' not found$"):
        resolve_config_file("here", what="campaign", **r)  # not tried here without here_first
    roots = dict(r, roots=[lib])
    msgs = []
    for name in (str(tmp_path / "out.yaml"), str(tmp_path / "absent.yaml"), "../out.yaml", "a\x00b", "x" * 5000):
        with pytest.raises(MyError) as exc:
            resolve_config_file(name, shown=lambda s: "<p>", **roots)
        msgs.append(str(exc.value))
    assert set(msgs) == {f"F: <p> is not inside the allowed directories ({lib})"}  # existence unsaid
    with pytest.raises(MyError, match=r"b.yml' is not a YAML file; allowed: names ending in .yaml$"):
        resolve_config_file("b.yml", suffixes=(".yaml",), **roots)
    with pytest.raises(MyError, match=r"^F: 'big' is larger than 99 bytes$"):
        resolve_config_file("big", max_bytes=99, **roots)
    assert resolve_config_file("big", max_bytes=100, **roots) == lib / "big.yaml"
    with pytest.raises(MyError, match=r"^F: gone: .*gone.yaml'$"):
        resolve_config_file("gone", messages={"missing": "gone: {file}"}, **roots)
