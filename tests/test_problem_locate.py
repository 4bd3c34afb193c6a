"""The line locator behind problem-file error messages (graspopt.problemfile.locate)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from graspopt import problemfile as pf
from graspopt.problemfile.locate import KeyLines, split_key, statement_lines

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
ANALYTIC = sorted((ROOT / "problems" / "analytic").glob("*.toml"))

TRICKY = """\
# a comment with key = 1 and [[contacts]]
name = "a = b # not a comment"   # [limits]
description = '''
[[contacts]]
mu = 0.9
'''
"quoted.key" = 1
site."x.y".z = 2

[contact_defaults]   # trailing comment
mu = 0.5

[[contacts]]
position = [0.05, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
label = "[not a header]"

[[ contacts ]]
position = [
    -0.05,
    0.0,   # mu = 3
    0.0,
]
normal = [-1.0, 0.0, 0.0]

[limits]
hand_jacobian = [
    [1.0],
    [2.0]
]
note = \"\"\"
joint_torque_limits = [1]
\"\"\"

[[analysis]]
kind = "force_closure"
expect.margin = { value = 1.0, source = "closed form" }

[[analysis]]
kind = "min_friction"

[analysis.expect.mu_star]
value = 0.25
"""


def _line(text: str, needle: str, nth: int = 1) -> int:
    """1-based number of the nth line that starts with ``needle`` (after indentation)."""
    return [k for k, ln in enumerate(text.splitlines(), 1) if ln.lstrip().startswith(needle)][nth - 1]


def test_tricky_text_is_valid_toml():
    doc = tomllib.loads(TRICKY)
    assert doc["description"].startswith("[[contacts]]") and len(doc["contacts"]) == 2


@pytest.mark.parametrize("path, needle", [
    (("name",), 'name = "a = b'),
    (("description",), "description = '''"),
    (("quoted.key",), '"quoted.key" = 1'),
    (("site",), 'site."x.y".z'),
    (("site", "x.y", "z"), 'site."x.y".z'),
    (("contact_defaults",), "[contact_defaults]"),
    (("contact_defaults", "mu"), "mu = 0.5"),
    (("contacts",), ("[[contacts]]", 2)),                  # the array: its first table (the 1st is in a string)
    (("contacts", 0), ("[[contacts]]", 2)),
    (("contacts", 0, "label"), 'label = "[not a header]"'),
    (("contacts", 1), "[[ contacts ]]"),                   # spaces inside the brackets
    (("contacts", 1, "position"), ("position = [", 2)),
    (("contacts", 1, "position", 1), ("position = [", 2)),  # inside a value: the key's line
    (("contacts", 1, "normal"), "normal = [-1.0"),
    (("contacts", 1, "mu"), "[[ contacts ]]"),              # missing key: its table
    (("limits", "hand_jacobian", 1, 0), "hand_jacobian = ["),
    (("limits", "note"), 'note = """'),
    (("limits", "joint_torque_limits"), "[limits]"),        # only inside a string: not a key
    (("analysis", 0, "expect"), "expect.margin"),
    (("analysis", 0, "expect", "margin", "value"), "expect.margin"),
    (("analysis", 1), ("[[analysis]]", 2)),
    (("analysis", 1, "expect", "mu_star"), "[analysis.expect.mu_star]"),
    (("analysis", 1, "expect", "mu_star", "value"), "value = 0.25"),
])
def test_line_of_tricky_text(path, needle):
    needle, nth = needle if isinstance(needle, tuple) else (needle, 1)
    assert KeyLines.of(TRICKY).line_of(path) == _line(TRICKY, needle, nth)


def test_nothing_inside_strings_comments_or_multiline_values_counts():
    lines = KeyLines.of(TRICKY).lines
    assert ("contacts", 0, "mu") not in lines and ("contacts", 1, "mu") not in lines   # in a string, a comment
    assert ("mu",) not in lines and ("limits", "joint_torque_limits") not in lines
    starts = [n for n, _ in statement_lines(TRICKY)]
    assert _line(TRICKY, "[1.0],") not in starts and _line(TRICKY, "[2.0]") not in starts
    assert _line(TRICKY, "mu = 0.9") not in starts


def test_unknown_paths_fall_back_to_the_file():
    assert KeyLines.of(TRICKY).line_of(("nosuch", 3, "x")) == 1
    assert KeyLines.of("").line_of(("contacts",)) == 1


def test_split_key_decodes_quoted_parts():
    assert split_key('a . "b.c" . \'d e\'') == ("a", "b.c", "d e")
    assert split_key('"tab\\tkey".x') == ("tab\tkey", "x")


def _leaf_paths(value, path=()):
    """Every key path of a parsed document, through tables and arrays of tables (not into value arrays)."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield path + (k,)
            yield from _leaf_paths(v, path + (k,))
    elif isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
        for i, v in enumerate(value):
            yield from _leaf_paths(v, path + (i,))


@pytest.mark.parametrize("path", ANALYTIC[::4], ids=[p.stem for p in ANALYTIC[::4]])
def test_every_key_of_the_analytic_files_is_located_on_its_own_line(path):
    text = path.read_text()
    lines = text.splitlines()
    located = KeyLines.of(text)
    for fpath in _leaf_paths(tomllib.loads(text)):
        key = fpath[-1]
        line = lines[located.line_of(fpath) - 1]
        assert str(key) in line, (fpath, line)


# ------------------------------------------------------------------------ through the loader
BASE = """\
format = "graspopt.problem/1"
description = '''
[[contacts]]
mu = "not a number"
'''

[[contacts]]
position = [0.05, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
mu = 0.5

[[contacts]]
position = [
    -0.05, 0.0, 0.0,
]
normal = [-1.0, 0.0, 0.0]   # "mu = 2" in a comment
mu = 0.5

[[analysis]]
kind = "force_closure"
"""


def _err(text: str) -> pf.ProblemFileError:
    with pytest.raises(pf.ProblemFileError) as info:
        pf.loads_problem(text, "x.toml")
    return info.value


def test_errors_after_a_multiline_string_and_array_name_the_right_line():
    assert pf.loads_problem(BASE).grasp.m == 2
    err = _err(BASE.replace("mu = 0.5", 'mu = "high"', 2).replace('mu = "high"', "mu = 0.5", 1))
    assert (err.field, err.line) == ("contacts[1].mu", _line(BASE, "mu = 0.5", 2))
    err = _err(BASE.replace('normal = [-1.0, 0.0, 0.0]', 'normal = [-1.0, 0.0, "x"]'))
    assert (err.field, err.line) == ("contacts[1].normal[2]", _line(BASE, "normal = [-1.0"))
    err = _err(BASE.replace("    -0.05, 0.0, 0.0,", '    -0.05, "y", 0.0,'))
    assert (err.field, err.line) == ("contacts[1].position[1]", _line(BASE, "position = [", 2))


def test_unknown_table_header_is_reported_on_its_line():
    text = BASE + "\n[analysis.expected.margin]\nvalue = 1.0\n"
    err = _err(text)
    assert err.field == "analysis[0].expected" and err.line == _line(text, "[analysis.expected.margin]")
    text = BASE.replace("[[contacts]]\nposition = [\n", "[[contact]]\nposition = [\n")
    err = _err(text)
    assert err.field == "contact" and err.line == _line(text, "[[contact]]")
