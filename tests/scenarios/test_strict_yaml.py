"""The strict YAML reader: ill-formed or unbounded input named; valid input as PyYAML reads it."""

import pytest
import yaml

from scenarios.runner import bundled
from scenarios.strict_yaml import (
    MAX_BYTES,
    MAX_DEPTH,
    YamlInputError,
    decode,
    excerpt,
    load_yaml,
    load_yaml_text,
)


@pytest.mark.parametrize("name", sorted(bundled()))
def test_bundled_scenarios_read_as_pyyaml_reads_them(name):
    path = bundled()[name]
    assert load_yaml(path) == yaml.safe_load(path.read_text())


def test_anchors_and_merges_read_as_pyyaml_reads_them():
    text = "m: &m {q: 1, r: 2}\nn: {<<: *m, q: 3}\nl: [*m, *m]\n"
    assert load_yaml_text(text, "f.yaml") == yaml.safe_load(text)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("a: 1\nb: 2\na: 3\n", ["line 3", "'a' appears twice", "line 1"]),
        ("w:\n  x: 1\n  x: 1\n", ["line 3", "'x' appears twice"]),
        ("a: 1\n5: 2\n", ["line 2", "keys must be strings"]),
        ("on: 1\n", ["line 1", "keys must be strings"]),
        ("? [1, 2]\n: 3\n", ["keys must be strings"]),
        ("seed: " + "9" * 5000 + "\n", ["line 1", "5000 digits"]),
        ("a: 1\n---\nb: 2\n", ["line 2", "second YAML document"]),
        ("a: [1, 2\n", ["not valid YAML", "line 2"]),
    ],
)
def test_ill_formed_documents_are_named_with_their_line(text, words):
    with pytest.raises(YamlInputError) as exc:
        load_yaml_text(text, "f.yaml")
    msg = str(exc.value)
    assert msg.startswith("f.yaml: ")
    for w in words:
        assert w in msg
    assert len(msg) < 300  # no echo of the input


def test_nesting_beyond_the_limit_is_refused_before_the_recursive_composer():
    ok = "x: " + "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1)
    load_yaml_text(ok, "f.yaml")
    for depth in (MAX_DEPTH + 1, 3000, 100_000):
        with pytest.raises(YamlInputError, match="nested more than"):
            load_yaml_text("x: " + "[" * depth + "]" * depth, "f.yaml")


def test_an_alias_bomb_is_refused_and_its_message_is_short():
    lines = ['a0: &a0 ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    with pytest.raises(YamlInputError, match="alias bomb") as exc:
        load_yaml_text("\n".join(lines), "f.yaml")
    assert len(str(exc.value)) < 200


@pytest.mark.parametrize(
    ("raw", "words"),
    [
        ("seed: é\n".encode("latin-1"), ["line 1", "0xe9", "not UTF-8"]),
        ("a: 1\nb: ü\n".encode("cp1252"), ["line 2", "not UTF-8"]),
        ("seed: 1\n".encode("utf-16"), ["UTF-16"]),
        (b"\x89PNG\r\n\x1a\n\x00\x00", ["NUL byte", "binary"]),
        (b"a: 1\n" + b"#" * MAX_BYTES, ["bytes, more than"]),
    ],
)
def test_bytes_that_are_not_utf8_text_are_named(raw, words):
    with pytest.raises(YamlInputError) as exc:
        decode(raw, "f.yaml")
    for w in words:
        assert w in str(exc.value)


def test_a_utf8_bom_is_accepted():
    assert load_yaml_text(decode("\ufeffa: 1\n".encode(), "f.yaml"), "f.yaml") == {"a": 1}


def test_files_that_are_missing_or_folders_are_named(tmp_path):
    with pytest.raises(YamlInputError, match="file not found"):
        load_yaml(tmp_path / "none.yaml")
    with pytest.raises(YamlInputError, match="a folder"):
        load_yaml(tmp_path)


def test_excerpt_is_short_and_ascii_for_any_value():
    assert excerpt("x" * 10_000).endswith("...") and len(excerpt("x" * 10_000)) == 60
    assert excerpt("\ud800") == "'\\ud800'"
    assert excerpt(10**5000).startswith("<integer of")
    loop: list = []
    loop.append(loop)
    assert excerpt(loop) == "<list of 1 items>"


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("seed: 2001-13-45\n", ["line 1", "timestamp"]),
        ("a: !!int abc\n", ["line 1", "as int"]),
        ("a: !!float abc\n", ["as float"]),
        ("a: !!bool x\n", ["as bool"]),
        ("a: !!timestamp x\n", ["as timestamp"]),
        ("f: {<<: {r: 1, r: 2}}\n", ["'r' appears twice"]),
        ("f: {<<: [{a: 1}, {1: 2}]}\n", ["keys must be strings"]),
    ],
)
def test_values_no_constructor_can_read_and_keys_hidden_in_merges_are_named(text, words):
    with pytest.raises(YamlInputError) as exc:
        load_yaml_text(text, "f.yaml")
    for w in words:
        assert w in str(exc.value)
