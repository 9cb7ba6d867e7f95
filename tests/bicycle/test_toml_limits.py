"""Bounded TOML: long dotted keys and deep nesting are refused before tomllib sees them."""

from __future__ import annotations

import tomllib

import pytest

from robi.bicycle import Bicycle, BicycleError, list_presets, load
from robi.bicycle.description import _preset_dir
from robi.bicycle.toml_limits import (
    MAX_CHARS,
    MAX_KEY_PARTS,
    MAX_NESTING,
    TomlTooComplex,
    check_toml_shape,
)


@pytest.mark.parametrize("text, found", [
    ("a" + ".a" * 20_000 + " = 1", "dotted key"),            # tomllib: 4-6 s, 1.5 GB
    ("[" + "a." * 5_000 + "a]\nx = 1", "dotted key"),         # a table header
    ("[[" + "a." * 100 + "a]]", "dotted key"),                # an array of tables
    ("x = {" + "a.b." * 40 + "c = 1}", "dotted key"),         # inside an inline table
    ("x = " + "[" * 600 + "]" * 600, "nested"),               # tomllib: RecursionError
    ("x = " + "{a = " * 600 + "1" + "}" * 600, "nested"),
    ("x = [1, [2, " + "[" * 40 + "]" * 42, "nested"),
])
def test_over_deep_text_is_refused_by_line_and_limit(text, found):
    with pytest.raises(BicycleError, match=found) as err:
        Bicycle.from_toml(text)
    assert "allowed: at most" in str(err.value) and "line 1" in str(err.value)


def test_a_long_dotted_key_costs_no_memory():
    import tracemalloc

    text = "a" + ".a" * 99_997 + " = 1"  # 200,000 characters: the web limit
    tracemalloc.start()
    with pytest.raises(BicycleError):
        Bicycle.from_toml(text)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 2_000_000  # bytes; tomllib took the server past 1.7 GB (OOM kill)


def test_the_limits_are_reached_but_not_passed():
    check_toml_shape("a" + ".a" * (MAX_KEY_PARTS - 1) + " = 1")
    check_toml_shape("x = " + "[" * MAX_NESTING + "]" * MAX_NESTING)
    with pytest.raises(TomlTooComplex):
        check_toml_shape("a" + ".a" * MAX_KEY_PARTS + " = 1")
    with pytest.raises(TomlTooComplex):
        check_toml_shape("x = " + "[" * (MAX_NESTING + 1) + "]" * (MAX_NESTING + 1))
    with pytest.raises(TomlTooComplex, match="characters"):
        check_toml_shape("#" * (MAX_CHARS + 1))


#: valid TOML lines whose strings hold dots, brackets, quotes and escapes
TRICKY = [
    's = "a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s.t.u.v.w.x.y.z.a.b.c.d.e.f.g.h.i"',
    "s = 'a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s.t.u.v.w.x.y.z.a.b.c.d.e.f.g.h.i'",
    's = "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[ {{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{"',
    's = "quote \\" inside, backslash \\\\"',
    's = """multi\nline "" with \\""" and ."""',
    's = """ends with quotes"""""',
    "s = '''literal ''' ",
    "s = '''ends with quotes'''''",
    's = """\\\\"""',
    "s = 'C:\\path\\'",
    '"quoted.key.with.dots.a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s.t.u.v.w.x.y.z.a.b.c.d" = 1',
    "'lit.key.a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s.t.u.v.w.x.y.z.a.b.c.d.e.f' = 2",
    "x = 1.5 # a comment with [[[ and a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s.t.u.v.w.x.y.z.a.b.c",
    "x = [1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5, 8.5, 9.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5, 8.5, "
    "9.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5, 8.5, 9.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5]",
    "t = {a = 1, b = {c = 2}, d = [1, 2], e = {}}",
    "u = [\n  1,\n  [2, 3], # comment ]\n  {a = 'x]'},\n]",
    "[table.sub]\nq = 1",
    "[[arr.of.tables]]\nq = 1",
]


@pytest.mark.parametrize("line", TRICKY)
def test_strings_and_comments_neither_count_nor_hide_a_deep_key(line):
    tomllib.loads(line)  # each is valid TOML
    check_toml_shape(line)  # … within the bounds, whatever its strings hold
    deep = "\nk" + ".k" * MAX_KEY_PARTS + " = 1"
    text = line + deep
    assert tomllib.loads(text)  # valid TOML, so tomllib would take it
    with pytest.raises(TomlTooComplex, match="dotted key"):
        check_toml_shape(text)  # the scan has come back in step after the string
    nested = "\nn = " + "[" * (MAX_NESTING + 1) + "]" * (MAX_NESTING + 1)
    with pytest.raises(TomlTooComplex, match="nested"):
        check_toml_shape(line + nested)


def test_every_preset_is_within_the_bounds():
    for name in list_presets():
        check_toml_shape((_preset_dir() / f"{name}.toml").read_text(encoding="utf-8"))
        load(name)


def test_an_oversized_file_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "huge.toml"
    with path.open("wb") as f:
        f.truncate(MAX_CHARS * 4 + 1)  # sparse: no disk used
    with pytest.raises(BicycleError, match="bytes; allowed: at most"):
        load(path)
