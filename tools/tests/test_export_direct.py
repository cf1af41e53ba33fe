"""The direct-convolution form of the normal head's full-resolution step."""

import pytest

torch = pytest.importorskip("torch")
onnx = pytest.importorskip("onnx")

from tools.liftfeat import export as ex  # noqa: E402
from tools.liftfeat import export_direct as direct  # noqa: E402
from tools.liftfeat.seeded import seeded_model  # noqa: E402

#: Small export size (multiples of 32, non-square).
H, W = 64, 96
#: Max abs difference allowed against the plain module, per output.
TOLERANCE = (1e-5, 1e-4, 1e-4)
#: Kernel taps of a 3x3 convolution.
TAPS = 9
#: Most inputs per output point that tract's direct convolution accepts.
DIRECT_MAX_K = 64


@pytest.mark.parametrize("channels, most, want", [
    (16, 7, [(0, 6), (6, 5), (11, 5)]),
    (4, 7, [(0, 4)]),
    (7, 7, [(0, 7)]),
    (8, 7, [(0, 4), (4, 4)]),
])
def test_channel_chunks_cover_every_channel_once(channels, most, want):
    assert direct.channel_chunks(channels, most) == want


@pytest.mark.parametrize("channels, most", [(0, 7), (5, 0), (-1, 3)])
def test_channel_chunks_reject_empty_sizes(channels, most):
    with pytest.raises(ValueError):
        direct.channel_chunks(channels, most)


def test_export_form_equals_the_module():
    model = seeded_model(7).eval()
    torch.manual_seed(0)
    image = torch.rand(1, 1, H, W)
    with torch.no_grad():
        want = model(image)
        got = ex.export_form(model)(image)
    for w, g, tol in zip(want, got, TOLERANCE):
        assert (w - g).abs().max().item() < tol


def test_full_resolution_convolutions_fit_the_direct_kernel(tmp_path):
    path = tmp_path / "m.onnx"
    ex.export(seeded_model(7).eval(), path, H, W)
    graph = onnx.load(str(path)).graph
    weights = {t.name: list(t.dims) for t in graph.initializer}
    shapes = {}
    for info in onnx.shape_inference.infer_shapes(onnx.load(str(path))).graph.value_info:
        shapes[info.name] = [d.dim_value for d in info.type.tensor_type.shape.dim]
    full_res = [n for n in graph.node if n.op_type == "Conv" and shapes.get(n.output[0], [0, 0, 0])[2:] == [H, W]]
    # conv1a, conv1b, upsampleDc's two halves over 3 chunks, convDepc over 5 chunks.
    assert len(full_res) == 2 + 2 * 3 + 5
    narrow = [n for n in full_res if weights[n.input[1]][0] <= direct.DIRECT_OUTPUTS]
    assert len(narrow) == 2 * 3 + 5
    for node in narrow:
        assert weights[node.input[1]][1] * TAPS <= DIRECT_MAX_K, node.name
