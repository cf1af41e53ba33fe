"""Tests of the normal-labelled training pairs: --depth-dir loader, batches, normal loss."""

import pytest

torch = pytest.importorskip("torch")
np = pytest.importorskip("numpy")
cv2 = pytest.importorskip("cv2")

from tools.train import depth_pairs  # noqa: E402
from tools.render.homography_pairs import make_pair, stack  # noqa: E402

SIDE = 96
CROP = 64
#: Depth slope of the test plane (millimetres per pixel along x).
SLOPE = 5.0
BASE_DEPTH = 1000.0


def _texture(seed, size=SIDE):
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.random((size, size)).astype(np.float32), (0, 0), 2.0)
    img = (img - img.min()) / (img.max() - img.min())
    return (img * 255).astype(np.uint8)


def _write_depth_dir(root, name="plane", depth=None):
    cv2.imwrite(str(root / f"{name}.png"), _texture(1))
    if depth is None:
        u = np.arange(SIDE, dtype=np.float32)
        depth = np.broadcast_to(BASE_DEPTH + SLOPE * u, (SIDE, SIDE)).copy()
    np.save(root / f"{name}.npy", depth.astype(np.float32))


def test_depth_dir_loads_plane_normals(tmp_path):
    _write_depth_dir(tmp_path)
    cv2.imwrite(str(tmp_path / "no_depth.png"), _texture(2))  # ignored: no .npy
    items = depth_pairs.load_depth_dir(tmp_path, CROP)
    assert [i.name for i in items] == ["plane.png"]
    n, valid = items[0].normals, items[0].valid
    # central difference over two pixels: dZ/du = 2 * SLOPE
    want = np.array([-2 * SLOPE, 0.0, 1.0]) / np.linalg.norm([2 * SLOPE, 0.0, 1.0])
    assert valid[1:-1, 1:-1].all() and not valid[0].any()
    assert np.allclose(n[:, 1:-1, 1:-1].reshape(3, -1).T, want, atol=1e-5)


def test_depth_dir_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        depth_pairs.load_depth_dir(tmp_path, CROP)
    _write_depth_dir(tmp_path, depth=np.ones((SIDE, SIDE + 1), np.float32))
    with pytest.raises(ValueError, match="differs"):
        depth_pairs.load_depth_dir(tmp_path, CROP)
    _write_depth_dir(tmp_path)
    with pytest.raises(ValueError, match="smaller"):
        depth_pairs.load_depth_dir(tmp_path, SIDE + 32)


def test_depth_pair_labels_only_the_first_view(tmp_path):
    _write_depth_dir(tmp_path)
    item = depth_pairs.load_depth_dir(tmp_path, CROP)[0]
    p = depth_pairs.depth_pair(item, np.random.default_rng(3), CROP, photo_cfg=None)
    assert p.img1.shape == p.img2.shape == (CROP, CROP)
    assert len(p.idx1) == len(p.idx2) > 0
    assert p.valid[0].mean() > 0.9 and not p.valid[1].any()
    # the first view is a crop of the image, and its labels the same crop
    hits = [(y, x) for y in range(SIDE - CROP + 1) for x in range(SIDE - CROP + 1)
            if np.array_equal(np.rint(p.img1 * 255).astype(np.uint8), item.image[y:y + CROP, x:x + CROP])]
    assert len(hits) == 1
    y, x = hits[0]
    assert np.array_equal(p.normals[0], item.normals[:, y:y + CROP, x:x + CROP])


def test_append_orders_labels_as_the_model_input(tmp_path):
    _write_depth_dir(tmp_path)
    items = depth_pairs.load_depth_dir(tmp_path, CROP)
    rng = np.random.default_rng(0)
    batch = stack([make_pair(_texture(5, 200), rng, CROP) for _ in range(2)])
    extra = depth_pairs.normal_pairs(7, 0, CROP, depth_items=items, depth=1)
    assert np.array_equal(extra[0].img1, depth_pairs.normal_pairs(7, 0, CROP, depth_items=items, depth=1)[0].img1)
    out = depth_pairs.append(batch, extra)
    assert out.img1.shape == out.img2.shape == (3, 1, CROP, CROP)
    assert out.normals.shape == (6, 3, CROP, CROP) and out.normal_valid.shape == (6, CROP, CROP)
    # model order: first views 0..2, then second views 3..5; only index 2 (first view of the depth pair)
    assert [bool(v.any()) for v in out.normal_valid] == [False, False, True, False, False, False]
    assert torch.equal(out.normals[2], torch.from_numpy(extra[0].normals[0]))
    assert len(out.idx1) == 3


def _random_teacher(x):
    """Seeded random descriptors and logits in the teacher's shapes."""
    g = torch.Generator().manual_seed(2)
    h, w = x.shape[2] // 8, x.shape[3] // 8
    return torch.randn(len(x), 64, h, w, generator=g), torch.randn(len(x), 65, h, w, generator=g)


def _normal_batch(tmp_path, rng):
    """One homography pair plus one depth-labelled pair, and a seeded model."""
    from tools.liftfeat.model import LiftFeat

    _write_depth_dir(tmp_path)
    items = depth_pairs.load_depth_dir(tmp_path, CROP)
    batch = depth_pairs.append(stack([make_pair(_texture(6, 200), rng, CROP)]),
                               depth_pairs.normal_pairs(1, 0, CROP, depth_items=items, depth=1))
    torch.manual_seed(0)
    return batch, LiftFeat()


def test_batch_losses_include_the_normal_term(tmp_path):
    from tools.train.train import LossWeights, batch_losses

    rng = np.random.default_rng(1)
    batch, model = _normal_batch(tmp_path, rng)
    teacher = _random_teacher
    total, parts = batch_losses(model, teacher, batch, torch.Generator().manual_seed(0), LossWeights(), bf16=False)
    assert 0.0 < parts["normal"] <= np.pi
    total.backward()
    assert model.depth_head.convDepc.weight.grad.abs().sum() > 0
    _, parts0 = batch_losses(model, teacher, stack([make_pair(_texture(6, 200), rng, CROP)]),
                                     torch.Generator().manual_seed(0), LossWeights(), bf16=False)
    assert "normal" not in parts0


def test_rendered_pair_has_labels_on_both_views():
    from tools.render.textures import make_texture

    textures = [make_texture(np.stack([_texture(s, 128)] * 3, axis=2), f"t{s}") for s in (1, 2)]
    p = depth_pairs.rendered_pair(textures, np.random.default_rng(4), CROP, photo_cfg=None)
    assert p.img1.shape == p.img2.shape == (CROP, CROP)
    assert p.normals.shape == (2, 3, CROP, CROP) and p.valid.shape == (2, CROP, CROP)
    assert p.valid[0].any() and p.valid[1].any()
    norms = np.linalg.norm(p.normals[0][:, p.valid[0]], axis=0)
    assert np.allclose(norms, 1.0, atol=1e-5)
    assert len(p.idx1) == len(p.idx2) > 0


def test_zero_weight_terms_are_logged_but_give_no_gradient(tmp_path):
    from tools.train.train import LossWeights, batch_losses

    batch, model = _normal_batch(tmp_path, np.random.default_rng(1))
    keypoints_only = LossWeights(desc_lifted=0.0, normal=0.0)
    total, parts = batch_losses(model, _random_teacher, batch, torch.Generator().manual_seed(0),
                                keypoints_only, bf16=False)
    assert parts["normal"] > 0.0 and parts["desc_lifted"] > 0.0
    total.backward()
    assert model.depth_head.convDepc.weight.grad is None
    assert model.keypoint_head.conv.weight.grad.abs().sum() > 0
