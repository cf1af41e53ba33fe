"""The comparison harness's helpers: per-round ratios, child processes, sizes."""

import sys

import pytest

from tools.bench import stats
import argparse
import types

from tools.bench.compare import our_variants, parse_knob, parse_size


def test_ratio_is_the_median_of_per_round_ratios():
    # Round ratios 0.5, 2.0, 1.0: the median is 1.0, not the ratio of medians (1.5 / 2).
    assert stats.ratio_per_round([1.0, 4.0, 1.5], [2.0, 2.0, 1.5]) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        stats.ratio_per_round([1.0], [0.0])


def test_failing_child_raises_with_its_stderr():
    with pytest.raises(RuntimeError, match="boom"):
        stats.run_checked([sys.executable, "-c", "import sys; sys.exit('boom')"])


def test_size_parses_width_by_height():
    assert parse_size("640x480") == (640, 480)
    with pytest.raises(Exception):
        parse_size("640")


def test_checked_child_returns_its_stdout():
    assert stats.run_checked([sys.executable, "-c", "print('ok')"]).strip() == "ok"


def test_child_sees_the_added_environment():
    code = "import os; print(os.environ['TRACT_TEST_KNOB'])"
    assert stats.run_checked([sys.executable, "-c", code], {"TRACT_TEST_KNOB": "7"}).strip() == "7"


def test_knobs_parse_and_add_one_variant_per_graph():
    assert parse_knob("TRACT_AMX_BF16=1") == ("TRACT_AMX_BF16", "1")
    for bad in ("TRACT_AMX_BF16", "AMX=1"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_knob(bad)
    args = types.SimpleNamespace(onnx="f.onnx", int8="q.onnx", tract_knob=[("TRACT_AMX_BF16", "1")])
    assert our_variants(args) == {
        "liftfeat fp32": ("f.onnx", None, ()),
        "liftfeat fp32 TRACT_AMX_BF16=1": ("f.onnx", {"TRACT_AMX_BF16": "1"}, ()),
        "liftfeat int8": ("q.onnx", None, ()),
        "liftfeat int8 TRACT_AMX_BF16=1": ("q.onnx", {"TRACT_AMX_BF16": "1"}, ()),
    }
    args.tract_knob = []
    assert our_variants(args, "f.lfc") == {
        "liftfeat fp32": ("f.onnx", None, ()),
        "liftfeat fp32 compiled": ("f.lfc", None, ()),
        "liftfeat int8": ("q.onnx", None, ()),
    }


def test_tract_only_adds_the_fp32_graph_without_each_native_part():
    args = types.SimpleNamespace(onnx="f.onnx", int8=None, tract_knob=[], tract_only=True)
    assert our_variants(args) == {
        "liftfeat fp32": ("f.onnx", None, ()),
        "liftfeat fp32 heads and lifting in tract": ("f.onnx", None, ("--no-native-heads",)),
        "liftfeat fp32 native stem only": ("f.onnx", None, ("--no-native-normals",)),
        "liftfeat fp32 tract only": ("f.onnx", None, ("--no-native-stem", "--no-native-normals")),
    }
