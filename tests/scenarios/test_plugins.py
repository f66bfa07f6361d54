"""Plugins: import paths, protocol checks, and the bundled implementations satisfy them."""

import numpy as np
import pytest

from fusion import GridGeometry
from scenarios.mission import REFERENCE_CALIBRATION, make_plugins
from scenarios.plugins import (
    Fuser,
    GridFuser,
    PluginError,
    Segmenter,
    ThresholdSegmenter,
    load_plugin,
)
from scenarios.runner import prepare
from sensors.calibration import load_calibration


def test_bundled_implementations_load_by_path():
    assert load_plugin("scenarios.plugins:GridFuser", Fuser) is GridFuser
    assert load_plugin("scenarios.plugins:ThresholdSegmenter", Segmenter) is ThresholdSegmenter


def test_bad_paths_and_classes_are_named():
    with pytest.raises(PluginError, match="import path"):
        load_plugin("nocolon", Fuser)
    with pytest.raises(PluginError, match="cannot import 'no_such_module'"):
        load_plugin("no_such_module:X", Fuser)
    with pytest.raises(PluginError, match="has no 'Nope'"):
        load_plugin("scenarios.plugins:Nope", Fuser)
    with pytest.raises(PluginError, match="missing apply, advance_to, alarms, probability"):
        load_plugin("scenarios.plugins:ThresholdSegmenter", Fuser)


class NoFireSegmenter:
    """A user's segmenter: sees no fire anywhere (for the plugin plumbing test)."""

    def __init__(self, **_):
        self.calls = 0

    def segment_ir(self, counts):
        self.calls += 1
        return np.zeros(counts.shape, bool)

    def segment_visual(self, rgb):
        return np.zeros(rgb.shape[:2], bool)

    def reset(self):
        pass


def test_make_plugins_builds_the_named_classes_with_the_scenario_models():
    s = prepare("paper_field_test", quick=True)
    geo = GridGeometry.flat((100.0, 100.0), 1.0, (20, 30))
    seg, fus, models = make_plugins(
        s, geo, segmenter="tests.scenarios.test_plugins:NoFireSegmenter"
    )
    assert isinstance(seg, NoFireSegmenter) and isinstance(fus, GridFuser)
    assert fus.grid.geometry is geo and fus.tracker.config.period_s == s.fuser.alarm_period_s
    assert models["uv"].h_aperture_deg == s.vehicle("searcher").sensors.uv.h_aperture_deg
    seg2, _, _ = make_plugins(s, geo)
    assert isinstance(seg2, ThresholdSegmenter)
    # the committed reference calibration supplies the trained IR threshold
    assert (
        seg2.ir_threshold_counts
        == load_calibration(REFERENCE_CALIBRATION).meta["ir_threshold_counts"]
    )
