"""Plugins: import paths, protocol checks, and the bundled implementations satisfy them."""

import pytest

from scenarios.plugins import (
    Fuser,
    GridFuser,
    PluginError,
    Segmenter,
    ThresholdSegmenter,
    load_plugin,
)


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
