"""ONNX export: graph contract and numerical agreement with PyTorch."""

import collections

import pytest

torch = pytest.importorskip("torch")
onnx = pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

from tools.liftfeat import export as ex  # noqa: E402
from tools.liftfeat.seeded import seeded_model  # noqa: E402

#: Small export size (multiples of 32, non-square).
H, W = 64, 96
#: Max abs difference allowed per output (logits are ~10 in magnitude).
TOLERANCE = {"descriptors": 1e-4, "logits": 1e-3, "normals": 1e-4}
#: Fine-matcher first layer shape; must not appear in the graph.
FINE_MATCHER_SHAPE = (512, 128)
#: Distinct x2 upsamplings in the graph: upsample4, upsample5 and one per
#: depth-head step (its two calls on the same tensor are merged on export).
UPSAMPLINGS = 5
#: Slices of one separable x2 upsampling: 4 per axis, 2 axes.
SLICES_PER_UPSAMPLING = 8
#: Channel chunks of the full-resolution normal step's input (export_direct).
DIRECT_SLICES = 3


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    path = tmp_path_factory.mktemp("ckpt") / "seeded.pth"
    torch.save(seeded_model(7).state_dict(), path)  # authors' format: plain state_dict
    return path


def test_fixed_export_contract_and_diff(checkpoint, tmp_path):
    model = ex.build_model(checkpoint=checkpoint)
    out = tmp_path / "m.onnx"
    ex.export(model, out, H, W)
    graph_model = onnx.load(str(out))
    assert max(o.version for o in graph_model.opset_import if o.domain in ("", "ai.onnx")) >= ex.OPSET
    assert [i.name for i in graph_model.graph.input] == ["image"]
    assert [o.name for o in graph_model.graph.output] == ["descriptors", "logits", "normals"]
    dims = [[d.dim_value for d in o.type.tensor_type.shape.dim] for o in graph_model.graph.output]
    assert dims == [[1, 64, H // 8, W // 8], [1, 65, H // 8, W // 8], [1, 3, H, W]]
    ops = collections.Counter(n.op_type for n in graph_model.graph.node)
    assert ops["BatchNormalization"] == 0 and ops["InstanceNormalization"] == 1
    # Upsampling is separable (no Resize); the per-cell unfold adds no Slice.
    assert ops["Resize"] == 0
    assert ops["Slice"] == UPSAMPLINGS * SLICES_PER_UPSAMPLING + DIRECT_SLICES
    shapes = {tuple(t.dims) for t in graph_model.graph.initializer}
    assert FINE_MATCHER_SHAPE not in shapes
    diffs = ex.compare(model, out, ex.check_image(H, W))
    for name, diff in diffs.items():
        assert diff < TOLERANCE[name], (name, diff)


def test_dynamic_export_runs_at_two_sizes(checkpoint, tmp_path):
    model = ex.build_model(checkpoint=checkpoint)
    out = tmp_path / "d.onnx"
    ex.export(model, out, H, W, dynamic=True)
    for h, w in ((H, W), (H + 32, W + 64)):
        diffs = ex.compare(model, out, ex.check_image(h, w))
        for name, diff in diffs.items():
            assert diff < TOLERANCE[name], (h, w, name, diff)


@pytest.mark.parametrize("shape", [(1, 3, 1, 1), (1, 2, 1, 5), (1, 4, 7, 3), (2, 8, 15, 20)])
def test_separable_upsampling_equals_interpolate(shape):
    from tools.liftfeat import layers

    x = torch.randn(*shape, generator=torch.Generator().manual_seed(sum(shape)))
    want = layers.upsample2x(x)
    got = layers.upsample2x_separable(x)
    assert got.shape == want.shape
    assert (got - want).abs().max().item() < 1e-6


def test_separable_upsampling_is_restored_after_export(tmp_path):
    from tools.liftfeat import heads, layers

    before = (layers.upsample2x, heads.upsample2x)
    ex.export(seeded_model(1), tmp_path / "r.onnx", H, W)
    assert (layers.upsample2x, heads.upsample2x) == before


def test_export_rejects_bad_size(tmp_path):
    with pytest.raises(ValueError):
        ex.export(seeded_model(1), tmp_path / "x.onnx", H + 8, W)


def test_cli_checkpoint(checkpoint, tmp_path, capsys):
    rc = ex.main(["--checkpoint", str(checkpoint), "--height", str(H), "--width", str(W), "--out", str(tmp_path / "c.onnx")])
    assert rc == 0
    assert "descriptors" in capsys.readouterr().out
