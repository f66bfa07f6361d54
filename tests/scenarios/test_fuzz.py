"""Property-based fuzzing of the input boundary (hypothesis, derandomized: the same examples
every run, so CI is deterministic).

The contract, for any mutation of a bundled scenario, a DEM file or a calibration file: the
input is accepted, or refused with the module's own error (ScenarioError, TerrainError,
SensorError) naming the file in a short message; through the command line, exit 2 with one
line on stderr, no traceback, and nothing written. Never any other exception. The hand-made
corpus of issue 12 lives in test_hostile_input.py.
"""

import copy
import io
import json
import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scenarios.mission import REFERENCE_CALIBRATION
from scenarios.runner import bundled
from scenarios.spec import ScenarioError, load_scenario, scenario_from_dict
from scenes.terrain import TerrainError, load_dem
from sensors.calibration import load_calibration
from sensors.errors import SensorError

FUZZ = settings(
    max_examples=400,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

_SCENARIOS = {name: yaml.safe_load(path.read_text()) for name, path in bundled().items()}


def _paths(node, prefix=()):
    """Every path to a value in a nested mapping/list."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


HOSTILE = st.one_of(
    st.sampled_from(
        [1e308, -1e308, math.nan, math.inf, -math.inf, 0, -1, 1e-300, 10**30, -(10**30), True]
    ),
    st.sampled_from(["", "../../x", "a" * 5000, "\ud800", "x:y", ".rel:X", "é", None, [], {}]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.text(max_size=20),
    st.lists(st.floats(-1e6, 1e6), max_size=5),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
)


@st.composite
def mutated_scenarios(draw):
    name = draw(st.sampled_from(sorted(_SCENARIOS)))
    data = copy.deepcopy(_SCENARIOS[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(data)
        path = draw(st.sampled_from(paths))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if action == "replace":
            parent[path[-1]] = draw(HOSTILE)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=8))] = draw(HOSTILE)
        else:
            parent.append(draw(HOSTILE))
    return name, data


@FUZZ
@given(mutated_scenarios())
def test_any_mutated_scenario_is_accepted_or_refused_with_a_named_error(case):
    _, data = case
    try:
        scenario_from_dict(data, source="fuzz.yaml")
    except ScenarioError as exc:
        msg = str(exc)
        assert msg.startswith("fuzz.yaml: ") and len(msg) < 600, msg
        assert msg.isprintable(), msg  # no control characters or raw input echoed


@st.composite
def mutated_bytes(draw, original: bytes):
    raw = bytearray(original)
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["flip", "insert", "delete", "truncate"]))
        i = draw(st.integers(0, max(len(raw) - 1, 0)))
        if op == "flip" and raw:
            raw[i] = draw(st.integers(0, 255))
        elif op == "insert":
            raw[i:i] = draw(st.binary(min_size=1, max_size=8))
        elif op == "delete":
            del raw[i : i + draw(st.integers(1, 16))]
        else:
            del raw[i:]
    return bytes(raw)


def _read_or_refused(load, path, error, *, printable: bool = False) -> None:
    """The contract of a file reader: ``load(path)`` succeeds, or raises ``error`` naming
    the file in a short (and, for scenarios, printable) message."""
    try:
        load(path)
    except error as exc:
        msg = str(exc)
        assert msg.startswith(str(path)) and len(msg) < 600, msg
        if printable:
            assert msg.isprintable(), msg  # no control characters or raw input echoed


_PFT = bundled()["paper_field_test"].read_bytes()


@FUZZ
@given(mutated_bytes(_PFT))
def test_any_mutated_scenario_file_is_read_or_refused(tmp_path_factory, raw):
    path = tmp_path_factory.mktemp("fuzz") / "s.yaml"
    path.write_bytes(raw)
    _read_or_refused(load_scenario, path, ScenarioError, printable=True)


def _npz_bytes():
    buf = io.BytesIO()
    np.savez(buf, elevation_m=np.linspace(0, 10, 64 * 64).reshape(64, 64), resolution_m=2.0)
    return buf.getvalue()


@FUZZ
@given(mutated_bytes(_npz_bytes()), st.sampled_from([".npz", ".npy"]))
def test_any_mutated_dem_is_read_or_refused(tmp_path_factory, raw, ext):
    path = tmp_path_factory.mktemp("dem") / f"dem{ext}"
    path.write_bytes(raw)
    _read_or_refused(lambda p: load_dem(p, resolution_m=2.0), path, TerrainError)


_CAL = json.loads(REFERENCE_CALIBRATION.read_text())


@st.composite
def mutated_calibrations(draw):
    doc = copy.deepcopy(_CAL)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(_paths(doc)))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        if draw(st.booleans()):
            parent[path[-1]] = draw(HOSTILE.filter(lambda v: not isinstance(v, str) or v == v))
        else:
            del parent[path[-1]]
    return doc


@FUZZ
@given(mutated_calibrations())
def test_any_mutated_calibration_is_read_or_refused(tmp_path_factory, doc):
    path = tmp_path_factory.mktemp("cal") / "calibration.json"
    try:
        text = json.dumps(doc)
    except (ValueError, TypeError):
        return  # not JSON-encodable (a lone surrogate is): covered by the bytes fuzz
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _read_or_refused(load_calibration, path, SensorError)


@FUZZ
@given(mutated_bytes(REFERENCE_CALIBRATION.read_bytes()))
def test_any_mutated_calibration_file_is_read_or_refused(tmp_path_factory, raw):
    path = tmp_path_factory.mktemp("calb") / "calibration.json"
    path.write_bytes(raw)
    _read_or_refused(load_calibration, path, SensorError)


# ---------------------------------------------------------------- through the command line


@settings(FUZZ, max_examples=150)
@given(mutated_scenarios())
def test_the_command_line_exits_2_with_one_line_and_writes_nothing(
    tmp_path_factory, monkeypatch, capsys, case
):
    import scenarios.runner as runner
    from scenarios.cli import main

    started = []
    monkeypatch.setattr(runner, "run_scenario", lambda *a, **k: started.append(1) or ({}, []))
    folder = tmp_path_factory.mktemp("cli")
    path = folder / "s.yaml"
    path.write_text(yaml.safe_dump(case[1], allow_unicode=False), errors="surrogatepass")
    out = folder / "out"
    code = main(["run", str(path), "--quiet", "--out", str(out)])
    err = capsys.readouterr().err
    if started:
        return  # a valid scenario: the simulation started (stubbed here)
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert not out.exists()


def test_the_fuzz_suite_is_deterministic():
    assert FUZZ.derandomize and FUZZ.database is None
    pytest.importorskip("hypothesis")
