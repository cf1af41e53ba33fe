"""Tests of the keypoint-softmax calibration folded into the head."""

import pytest

torch = pytest.importorskip("torch")

from tools.liftfeat.model import LiftFeat  # noqa: E402
from tools.liftfeat import calibration  # noqa: E402
from tools.train import calibrate  # noqa: E402


def _model():
    torch.manual_seed(0)
    m = LiftFeat().eval()
    with torch.no_grad():  # non-trivial BatchNorm affine and statistics
        bn = m.keypoint_head.bn
        bn.weight.uniform_(0.5, 1.5)
        bn.bias.uniform_(-1.0, 1.0)
        bn.running_mean.uniform_(-0.1, 0.1)
        bn.running_var.uniform_(0.5, 2.0)
    return m


@pytest.mark.parametrize("scale,offset", [(6.0, 0.0), (2.0, -3.0), (0.5, 1.5)])
def test_fold_rescales_the_logits_exactly(scale, offset):
    m = _model()
    x = torch.rand(1, 1, 64, 96, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        before = m.forward_train(x)
        calibration.fold(m, scale, offset)
        after = m.forward_train(x)
    want = calibration.calibrated_logits(before.logits.clone(), scale, offset)
    assert torch.allclose(after.logits, want, atol=1e-4 * scale)
    assert not torch.allclose(after.logits, before.logits)
    # descriptors and normals are untouched
    assert torch.equal(after.lifted, before.lifted) and torch.equal(after.normals, before.normals)


@pytest.mark.parametrize("scale,offset", [(0.0, 0.0), (-1.0, 0.0), (float("nan"), 0.0),
                                          (float("inf"), 0.0), (1.0, float("nan"))])
def test_fold_rejects_bad_parameters(scale, offset):
    m = _model()
    w = m.keypoint_head.bn.weight.clone()
    with pytest.raises(ValueError):
        calibration.fold(m, scale, offset)
    assert torch.equal(m.keypoint_head.bn.weight, w)


def test_fixed_folds_the_given_values_without_a_search(tmp_path):
    src, out = tmp_path / "in.pth", tmp_path / "out.pth"
    m = _model()
    torch.save(m.state_dict(), src)
    assert calibrate.main(["--checkpoint", str(src), "--out", str(out), "--fixed", "6,-2"]) == 0
    calibration.fold(m, 6.0, -2.0)
    got = torch.load(out, weights_only=True)
    assert all(torch.equal(got[k], v) for k, v in m.state_dict().items())
    with pytest.raises(SystemExit):
        calibrate.main(["--checkpoint", str(src), "--out", str(out), "--fixed", "6"])
