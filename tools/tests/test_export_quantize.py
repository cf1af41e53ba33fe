"""int8 QDQ quantisation and the drift report (needs the fetched photos)."""

import collections

import pytest

torch = pytest.importorskip("torch")
onnx = pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

from tools.liftfeat import drift, export as ex  # noqa: E402
from tools.liftfeat.photos import PHOTO_DIR, calibration_photos, evaluation_photos  # noqa: E402
from tools.liftfeat.quantize import DEFAULT_EXCLUDE, quantize  # noqa: E402
from tools.liftfeat.seeded import seeded_model  # noqa: E402

#: Small model size for a fast test.
H, W = 64, 96
#: Standard ONNX domain names.
STANDARD_DOMAINS = ("", "ai.onnx")

needs_photos = pytest.mark.skipif(
    not (PHOTO_DIR / "index.tsv").is_file(), reason="run python -m tools.data.fetch first"
)


def test_calibration_and_evaluation_photos_are_disjoint():
    if not (PHOTO_DIR / "index.tsv").is_file():
        pytest.skip("no fetched photos")
    cal, ev = set(calibration_photos()), set(evaluation_photos())
    assert cal and ev and not (cal & ev)


@needs_photos
def test_quantize_conv_only_qdq_and_drift(tmp_path):
    f32 = tmp_path / "f32.onnx"
    int8 = tmp_path / "int8.onnx"
    ex.export(seeded_model(3), f32, H, W)
    used = quantize(f32, int8, count=2)
    assert len(used) == 2
    graph = onnx.load(str(int8)).graph
    ops = collections.Counter(n.op_type for n in graph.node)
    assert ops["QuantizeLinear"] > 0 and ops["DequantizeLinear"] > 0
    assert all(n.domain in STANDARD_DOMAINS for n in graph.node)
    produced_by = {o: n for n in graph.node for o in n.output}
    for node in graph.node:
        if node.op_type == "MatMul":  # the lifting stays float
            assert all(produced_by.get(i) is None or produced_by[i].op_type != "DequantizeLinear" for i in node.input)
        if node.op_type == "Conv":  # the first convolution stays float by default
            kept_float = any(pattern in node.name for pattern in DEFAULT_EXCLUDE)
            weight_source = produced_by.get(node.input[1])
            assert (weight_source is not None and weight_source.op_type == "DequantizeLinear") != kept_float, node.name
    assert any(n.op_type == "Conv" and "/conv1a/" in n.name for n in graph.node)
    size, rows = drift.measure(f32, int8, count=1)
    assert size == (H, W) and len(rows) == 1
    assert 0.0 <= rows[0]["iou"] <= 1.0 and rows[0]["kp_f32"] > 0
    text, mean = drift.report(size, rows, f32, int8)
    assert "IoU" in text and set(mean) >= {"iou", "agreement"}


@needs_photos
def test_a_dynamic_export_quantises_to_a_dynamic_model_that_runs_at_two_sizes(tmp_path):
    ort = pytest.importorskip("onnxruntime")
    np = pytest.importorskip("numpy")
    f32 = tmp_path / "f32.onnx"
    int8 = tmp_path / "int8.onnx"
    ex.export(seeded_model(3), f32, H, W, dynamic=True)
    quantize(f32, int8, count=1, size=(H, W))
    model = onnx.load(str(int8))
    dims = model.graph.input[0].type.tensor_type.shape.dim
    assert not dims[2].dim_value and not dims[3].dim_value, "the input stays symbolic"
    assert len(model.graph.value_info) == 0, "no intermediate shapes with unbound symbols"
    session = ort.InferenceSession(str(int8))
    for h, w in ((H, W), (H + 32, W + 64)):
        outputs = session.run(None, {ex.INPUT_NAME: np.zeros((1, 1, h, w), np.float32)})
        assert outputs[0].shape[2:] == (h // 8, w // 8)


@needs_photos
def test_quantize_without_exclusions_quantises_every_conv(tmp_path):
    f32 = tmp_path / "f32.onnx"
    int8 = tmp_path / "int8.onnx"
    ex.export(seeded_model(3), f32, H, W)
    quantize(f32, int8, count=1, exclude=())
    graph = onnx.load(str(int8)).graph
    produced_by = {o: n for n in graph.node for o in n.output}
    convs = [n for n in graph.node if n.op_type == "Conv"]
    assert convs and all(produced_by[n.input[1]].op_type == "DequantizeLinear" for n in convs)


@needs_photos
def test_quantize_qoperator_per_tensor(tmp_path):
    f32 = tmp_path / "f32.onnx"
    int8 = tmp_path / "int8.onnx"
    ex.export(seeded_model(3), f32, H, W)
    quantize(f32, int8, count=1, exclude=(), quant_format="qoperator", per_channel=False)
    graph = onnx.load(str(int8)).graph
    ops = collections.Counter(n.op_type for n in graph.node)
    assert ops["QLinearConv"] > 0 and ops["Conv"] == 0
    inits = {t.name: t for t in graph.initializer}
    for node in graph.node:
        if node.op_type == "QLinearConv":  # inputs: x, x_scale, x_zp, w, w_scale, ...
            assert len(inits[node.input[4]].dims) == 0 or inits[node.input[4]].dims == [1]
