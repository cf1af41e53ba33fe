"""Tests of the snapshot average."""

import pytest

torch = pytest.importorskip("torch")

from tools.liftfeat.model import LiftFeat  # noqa: E402
from tools.train import average  # noqa: E402


def _state(seed):
    torch.manual_seed(seed)
    return LiftFeat().state_dict()


def test_average_is_the_mean_of_float_tensors_and_loads_strictly(tmp_path):
    a, b = _state(0), _state(1)
    a["keypoint_head.bn.num_batches_tracked"] = torch.tensor(7)
    b["keypoint_head.bn.num_batches_tracked"] = torch.tensor(9)
    paths = []
    for i, s in enumerate((a, b)):
        paths.append(tmp_path / f"{i}.pth")
        # The second as a training checkpoint, the first as a plain state_dict.
        torch.save(s if i == 0 else {"model": s, "step": 5}, paths[-1])
    out = tmp_path / "avg.pth"
    assert average.main(["--out", str(out), *map(str, paths)]) == 0
    avg = torch.load(out, weights_only=False)
    for k, v in a.items():
        if v.is_floating_point():
            assert torch.allclose(avg[k], (v + b[k]) / 2), k
    assert int(avg["keypoint_head.bn.num_batches_tracked"]) == 7
    LiftFeat().load_state_dict(avg, strict=True)


def test_different_networks_are_refused():
    a, b = _state(0), _state(1)
    b.pop(next(iter(b)))
    with pytest.raises(ValueError, match="other tensors"):
        average.average([a, b])
    with pytest.raises(ValueError, match="nothing"):
        average.average([])
