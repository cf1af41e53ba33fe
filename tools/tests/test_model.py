"""The network matches the authors' state_dict and its output contract."""

import pathlib

import pytest

torch = pytest.importorskip("torch")

from tools.liftfeat.model import LiftFeat, load_checkpoint  # noqa: E402
from tools.liftfeat.lifting import cells_of_normals  # noqa: E402

#: The 195 tensors of the authors' model: names, shapes, dtypes.
STATE_DICT_TSV = pathlib.Path(__file__).resolve().parents[1] / "liftfeat" / "state_dict.tsv"
#: A small valid input size (multiples of 32, non-square).
H, W = 64, 96
#: Tolerance on unit norms.
UNIT_TOL = 1e-5


def spec_rows():
    lines = STATE_DICT_TSV.read_text().splitlines()[1:]
    rows = {}
    for line in lines:
        name, shape, dtype = line.split("\t")
        dims = tuple(int(v) for v in shape.strip("()").split(",") if v.strip())
        rows[name] = (dims, dtype)
    return rows


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return LiftFeat().eval()


def test_state_dict_matches_spec(model):
    spec = spec_rows()
    assert len(spec) == 195
    ours = {k: (tuple(v.shape), str(v.dtype).removeprefix("torch.")) for k, v in model.state_dict().items()}
    assert set(ours) == set(spec)
    for name, expected in spec.items():
        assert ours[name] == expected, name


def test_output_shapes_and_unit_norms(model):
    with torch.no_grad():
        r, k, d = model(torch.rand(1, 1, H, W))
    assert r.shape == (1, 64, H // 8, W // 8)
    assert k.shape == (1, 65, H // 8, W // 8)
    assert d.shape == (1, 3, H, W)
    assert torch.allclose(r.norm(dim=1), torch.ones(1), atol=UNIT_TOL)
    assert torch.allclose(d.norm(dim=1), torch.ones(1), atol=UNIT_TOL)


def test_forward_train_consistent_with_forward(model):
    x = torch.rand(1, 1, H, W)
    with torch.no_grad():
        out = model.forward_train(x)
        r, k, d = model(x)
    assert out.raw.shape == (1, 64, H // 8, W // 8)
    assert out.lifted_cells.shape == (1, (H // 8) * (W // 8), 64)
    assert torch.equal(out.lifted, r) and torch.equal(out.logits, k) and torch.equal(out.normals, d)


def test_batch_items_are_independent(model):
    x = torch.rand(2, 1, H, W)
    with torch.no_grad():
        both = model.forward_train(x).lifted
        first = model.forward_train(x[:1]).lifted
    assert torch.allclose(both[:1], first, atol=1e-5)


def test_instance_norm_is_inside(model):
    x = torch.rand(1, 1, H, W)
    with torch.no_grad():
        a = model(x)[1]
        b = model(x * 0.5 + 0.2)[1]
    assert torch.allclose(a, b, atol=1e-3)


def test_cell_regrouping_matches_unfold():
    n = torch.randn(1, 3, H, W)
    ref = torch.nn.functional.unfold(n, kernel_size=8, stride=8).reshape(1, 192, H // 8, W // 8)
    assert torch.equal(cells_of_normals(n), ref)


def test_strict_load_of_saved_state_dict(model, tmp_path):
    path = tmp_path / "ckpt.pth"
    torch.save(model.state_dict(), path)
    loaded = load_checkpoint(path)
    x = torch.rand(1, 1, H, W)
    with torch.no_grad():
        for a, b in zip(model(x), loaded(x)):
            assert torch.equal(a, b)


def test_strict_load_rejects_missing_key(model, tmp_path):
    state = model.state_dict()
    state.pop("conv1a.bias")
    path = tmp_path / "bad.pth"
    torch.save(state, path)
    with pytest.raises(RuntimeError):
        load_checkpoint(path)
