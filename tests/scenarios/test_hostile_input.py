"""The issue-12 corpus of hostile scenario inputs, kept as regression examples.

Each case once gave a traceback, a hang, a misleading message or was accepted. Each must now
raise ScenarioError naming the file, the field path and the reason, in a short message.
"""

import copy
import zipfile

import numpy as np
import pytest
import yaml

from scenarios.runner import bundled
from scenarios.spec import ScenarioError, load_scenario, scenario_from_dict


def _base():
    return yaml.safe_load(bundled()["paper_field_test"].read_text())


def _set(path, value):
    """An edit that sets a dotted path (``fleet.0.start_m``) in the scenario mapping."""

    def edit(d):
        node = d
        parts = path.split(".")
        for p in parts[:-1]:
            node = node[int(p)] if p.isdigit() else node.setdefault(p, {})
        node[int(parts[-1]) if parts[-1].isdigit() else parts[-1]] = value

    return edit


CASES = [
    # numbers without an upper bound once overflowed, stalled or exhausted memory
    (_set("mission.speed_m_s", 1e308), "mission.speed_m_s", "rotorcraft"),
    (_set("world.wind_m_s", [1e308, 0]), "world.wind_m_s", "Beaufort"),
    (_set("world.terrain.relief_m", 1e12), "world.terrain.relief_m", "relief"),
    (_set("fleet.0.start_m", [100, 90, 1e9]), r"fleet\[0\].start_m", "<= 20000"),
    (_set("mission.spacing_m", 1e-9), "mission.spacing_m", "search lines"),
    (_set("fuser.uv_pose_samples", 10**9), "fuser.uv_pose_samples", "work-size"),
    (_set("world.clutter", {"buildings": 10**7}), "world.clutter.buildings", "work-size"),
    (
        _set("world.fires", [{"id": f"f{i}", "position_m": [200, 200]} for i in range(10**4)]),
        "world.fires",
        "10000 items",
    ),
    (_set("world.fires.0.diameter_m", 1e6), r"world.fires\[0\].diameter_m", "landscape"),
    (
        lambda d: d["world"]["fires"][0].update(position_m=[350, 175], diameter_m=150),
        r"world.fires\[0\].diameter_m",
        "reaches beyond",
    ),
    (_set("duration_s", 1e9), "duration_s", "a day"),
    (_set("mission.speed_m_s", 1e-320), "mission.speed_m_s", "crawl"),
    (_set("world.sun", {"irradiance_w_m2": 1e308}), "world.sun.irradiance_w_m2", "solar constant"),
    (_set("world.sun", {"air_temperature_k": 1e6}), "world.sun.air_temperature_k", "extremes"),
    # names that escaped out/ or broke the report
    (_set("name", "../../../x"), "name", "not a name"),
    (_set("name", "a" * 10**6), "name", "characters, more than"),
    (_set("name", "fire\ud800"), "name", "surrogate"),
    (_set("description", "x\udcff"), "description", "surrogate"),
    (_set("world.fires.0.id", "a/b"), r"world.fires\[0\].id", "not a name"),
    (_set("fleet.0.name", ".hidden"), r"fleet\[0\].name", "not a name"),
    # messages that blamed another field
    (_set("world.terrain.size_m", 10**6), "world.terrain.size_m", "at most 2000"),
]


@pytest.mark.parametrize(("edit", "path", "reason"), CASES)
def test_hostile_fields_are_named_in_short_messages(edit, path, reason):
    data = copy.deepcopy(_base())
    edit(data)
    with pytest.raises(ScenarioError, match=rf"^bad\.yaml: {path}: .*{reason}") as exc:
        scenario_from_dict(data, source="bad.yaml")
    assert len(str(exc.value)) < 400  # never an echo of the input


def test_unknown_keys_of_mixed_types_are_named(tmp_path):
    data = _base()
    data["world"][5] = 1  # a number as a key: once failed in sorted()
    data["world"]["zz"] = 2
    with pytest.raises(ScenarioError, match=r"world\.5: unknown key"):
        scenario_from_dict(data, source="bad.yaml")


def _scenario_with_dem(tmp_path, name, writer):
    dem = tmp_path / name
    writer(dem)
    data = _base()
    data["world"]["terrain"] = {"source": "file", "path": name, "size_m": 400, "resolution_m": 2}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _npy_as_npz(p):
    with open(p, "wb") as f:
        np.save(f, np.zeros((201, 201)))


def _corrupt_zip(p):
    p.write_bytes(b"PK\x03\x04" + b"\x00" * 40)


def _bad_crc(p):
    np.savez(p.with_suffix(".tmp.npz"), elevation_m=np.arange(201 * 201.0).reshape(201, 201))
    raw = bytearray(p.with_suffix(".tmp.npz").read_bytes())
    with zipfile.ZipFile(p.with_suffix(".tmp.npz")) as z:
        info = z.getinfo("elevation_m.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 200
    raw[start] ^= 0xFF  # one data byte flipped: the member's CRC no longer matches
    p.write_bytes(bytes(raw))
    p.with_suffix(".tmp.npz").unlink()


def _strings(p):
    np.savez(p, elevation_m=np.array([["a"] * 201] * 201))


def _npz_as_npy(p):
    with open(p, "wb") as f:
        np.savez(f, elevation_m=np.zeros((201, 201)))


@pytest.mark.parametrize(
    ("name", "writer", "reason"),
    [
        ("dem.npz", _npy_as_npz, "single .npy array named .npz"),
        ("dem.npz", _corrupt_zip, "cannot read"),
        ("dem.npz", _bad_crc, "cannot be read"),
        ("dem.npz", _strings, "must be numbers"),
        ("dem.npy", _npz_as_npy, "archive named .npy"),
    ],
)
def test_unreadable_dems_are_named_as_the_terrain_path(tmp_path, name, writer, reason):
    path = _scenario_with_dem(tmp_path, name, writer)
    with pytest.raises(ScenarioError, match=rf"world\.terrain\.path: .*{reason}") as exc:
        load_scenario(path)
    assert len(str(exc.value)) < 500


def test_a_good_dem_file_loads(tmp_path):
    path = _scenario_with_dem(
        tmp_path, "dem.npz", lambda p: np.savez(p, elevation_m=np.zeros((201, 201)))
    )
    assert load_scenario(path).world.terrain.source == "file"


# ------------------------------------------------------------------- command-line options

OPTION_CASES = [
    (["demo", "--seed", "-1"], "--seed"),
    (["calibrate", "--seed", "-1"], "--seed"),
    (["calibrate", "--views", "0"], "--views"),
    (["calibrate", "--views", "-5"], "--views"),
    (["bench", "fusion", "--large", "-5"], "--large"),
    (["bench", "fusion", "--repeats", "0"], "--repeats"),
    (["sweep", "lossy_network", "--workers", "0"], "--workers"),
    (["run", "lossy_network", "--seed", "9" * 5000], "--seed"),
]


@pytest.mark.parametrize(("argv", "option"), OPTION_CASES)
def test_out_of_range_options_exit_2_naming_the_option(argv, option, capsys):
    from scenarios.cli import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}" in err and "Traceback" not in err and len(err) < 1000


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["sweep", "lossy_network", "--seeds", "0:10000000000"], "more than the 100000"),
        (["sweep", "lossy_network", "--seeds", "3:1"], "holds no seed"),
        (["sweep", "lossy_network", "--param", "mission.spacing_m=[1"], "not valid YAML"),
        (["run", "lossy_network", "--snapshots", "nan,inf"], "not a time in the run"),
        (["run", "lossy_network", "--snapshots", "1,x"], "need numbers"),
    ],
)
def test_bad_option_values_exit_2_with_one_line(argv, words, tmp_path, capsys):
    from scenarios.cli import main

    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def _scenario_with_calibration(tmp_path, text):
    """A scenario file whose fuser reads ``cal.json`` holding ``text``."""
    (tmp_path / "cal.json").write_text(text)
    data = _base()
    data["fuser"]["calibration"] = "cal.json"
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_bad_calibration_file_is_named_as_fuser_calibration(tmp_path):
    path = _scenario_with_calibration(tmp_path, '{"uv": {"p_d": true}}')
    with pytest.raises(ScenarioError, match=r"s\.yaml: fuser\.calibration: .*cal\.json: "):
        load_scenario(path)


def test_scenes_errors_are_reported_in_the_scenario_files_names():
    from scenarios.mission import scenario_field_names as names

    assert names("world.vehicles[1].start_m: need three") == "fleet[1].start_m: need three"
    assert names("world.fires[0] ('shrub').centre_xy_m: (1, 2) lies outside") == (
        "world.fires[0].position_m: (1, 2) lies outside"
    )
    assert names("world.distractors[2].distractor_id: duplicate") == (
        "world.distractors[2].id: duplicate"
    )
    assert names("the DEM is flat") == "world: the DEM is flat"


def test_bad_gl_environment_variables_exit_2_before_mujoco_is_imported(tmp_path):
    import os
    import subprocess
    import sys

    from scenarios.cli import EnvironmentProblem, check_environment

    check_environment({"MUJOCO_GL": "egl", "FIREBENCH_GL": "osmesa"})
    for env in ({"MUJOCO_GL": "bogus"}, {"FIREBENCH_GL": "vulkan"}):
        with pytest.raises(EnvironmentProblem, match=next(iter(env))):
            check_environment(env)
    done = subprocess.run(
        [sys.executable, "-m", "scenarios.cli", "list"],
        env={**os.environ, "MUJOCO_GL": "bogus"},
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert done.stderr.strip().startswith("firebench list: environment: MUJOCO_GL")
    assert done.stderr.count("\n") == 1


@pytest.mark.parametrize(
    "mutate",
    [
        lambda d: d["uv"].update(range=[1]),
        lambda d: d["uv"].update(range={"taper": 5}),
        lambda d: d["ir"]["pixel"].update(n_fire_px="abc") if d["ir"].get("pixel") else None,
    ],
)
def test_calibration_contents_the_models_cannot_use_are_named_before_work(tmp_path, mutate):
    import json

    from scenarios.mission import REFERENCE_CALIBRATION

    doc = json.loads(REFERENCE_CALIBRATION.read_text())
    mutate(doc)
    path = _scenario_with_calibration(tmp_path, json.dumps(doc))
    with pytest.raises(ScenarioError, match=r"s\.yaml: fuser\.calibration: .*cal\.json"):
        load_scenario(path)


def _npz_bomb(p):
    np.savez_compressed(p, elevation_m=np.zeros((6000, 6000)))  # 288 MB inflated, <1 MB on disk


def _png_bomb(p):
    import cv2

    cv2.imwrite(str(p), np.zeros((5000, 5000), np.uint16))


@pytest.mark.parametrize(
    ("name", "writer", "reason"),
    [("dem.npz", _npz_bomb, "bytes of data"), ("dem.png", _png_bomb, "samples, more than")],
)
def test_dems_that_inflate_beyond_the_limit_are_refused_before_decoding(
    tmp_path, name, writer, reason
):
    path = _scenario_with_dem(tmp_path, name, writer)
    with pytest.raises(ScenarioError, match=rf"world\.terrain\.path: .*{reason}"):
        load_scenario(path)


def test_a_failed_campaign_run_is_classified_as_bad_input_or_defect():
    import json

    from scenarios.errors import RunFailure

    bad = RunFailure(ScenarioError("s.yaml: world.fires[0].position_m: on water"))
    defect = RunFailure(ZeroDivisionError("division by zero"))
    assert bad.input_error and not defect.input_error
    assert bad == "ScenarioError: s.yaml: world.fires[0].position_m: on water"
    assert json.loads(json.dumps({"e": defect})) == {"e": "ZeroDivisionError: division by zero"}
    assert len(RunFailure(RuntimeError("x" * 10_000))) == 500


def _npy_header_bomb(p):
    header = {"descr": "<f8", "fortran_order": False, "shape": (100_000, 100_000)}
    with open(p, "wb") as f:
        np.lib.format.write_array_header_1_0(f, header)  # 10^10 samples declared, none stored


def _huge_elevations(p):
    np.save(p, np.full((201, 201), 1e308))


@pytest.mark.parametrize(
    ("writer", "reason"),
    [(_npy_header_bomb, "holds 80000000000 bytes"), (_huge_elevations, "Mariana")],
)
def test_dems_declaring_too_much_or_absurd_heights_are_named(tmp_path, writer, reason):
    path = _scenario_with_dem(tmp_path, "dem.npy", writer)
    with pytest.raises(ScenarioError, match=rf"world\.terrain\.path: .*{reason}"):
        load_scenario(path)
