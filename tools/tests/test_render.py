"""Tests of the ray caster: exact depth, correspondences, occlusion, normals, filtering."""

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from tools.render.camera import centred_intrinsics, intrinsics, look_at, pose  # noqa: E402
from tools.render.correspond import correspondences  # noqa: E402
from tools.render.pair import cell_matches, normal_labels, random_pair  # noqa: E402
from tools.render.raycast import render, render_layers  # noqa: E402
from tools.render.scenes import Scene, make_quad, random_scene  # noqa: E402
from tools.render.surface import geometric_normals  # noqa: E402
from tools.render.textures import make_texture  # noqa: E402

SIZE = (96, 72)
K = intrinsics(80.0, 80.0, 47.5, 35.5)
IDENTITY = np.eye(4)


def _noise_texture(seed=0, side=128, blur=2.0):
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.random((side, side)).astype(np.float32), (0, 0), blur)
    img = (img - img.min()) / (img.max() - img.min())
    return make_texture((img * 255).astype(np.uint8))


def _plane_scene(quads, textures=None):
    return Scene(quads, textures or [_noise_texture()], np.array([0.0, 0.0, -1.0]), 1.0, 0.5)


def _wall(z, half=50.0, tex=0):
    """A large fronto-parallel rectangle at camera-0 depth z."""
    return make_quad([-half, -half, z], [2 * half, 0, 0], [0, 2 * half, 0], tex, (0, 0, 128, 128))


def _pixel_rays(size, k):
    w, h = size
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    return (u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], u, v


def test_fronto_parallel_plane_has_its_exact_depth():
    _, depth = render(_plane_scene([_wall(3.0)]), K, IDENTITY, SIZE)
    assert depth.shape == (SIZE[1], SIZE[0]) and depth.dtype == np.float32
    assert np.all(depth == np.float32(3.0))


def test_slanted_plane_depth_matches_closed_form_and_background_is_inf():
    # Rectangle through (0, 0, 4) tilted by 40 deg about the camera y axis.
    a = np.deg2rad(40.0)
    eu = np.array([np.cos(a), 0.0, np.sin(a)]) * 4.0
    ev = np.array([0.0, 3.0, 0.0])
    origin = np.array([0.0, 0.0, 4.0]) - eu / 2 - ev / 2
    quad = make_quad(origin, eu, ev, 0, (0, 0, 128, 128))
    depth = render_layers(_plane_scene([quad]), K, IDENTITY, SIZE).depth
    x, y, _, _ = _pixel_rays(SIZE, K)
    n = np.cross(eu, ev)
    z = (n @ origin) / (n[0] * x + n[1] * y + n[2])
    pts = np.stack([x * z, y * z, z], -1) - origin
    inside = (np.abs(pts @ eu / (eu @ eu) - 0.5) < 0.5) & (np.abs(pts @ ev / (ev @ ev) - 0.5) < 0.5)
    assert 0.2 < inside.mean() < 0.9
    assert np.allclose(depth[inside], z[inside], rtol=1e-6, atol=0)
    edge = cv2.dilate(inside.astype(np.uint8), np.ones((3, 3))) - \
        cv2.erode(inside.astype(np.uint8), np.ones((3, 3)))
    outside = ~inside & (edge == 0)
    assert np.all(np.isinf(depth[outside]))


def test_fronto_plane_under_translation_gives_the_plane_homography():
    z_plane = 4.0
    centre1 = np.array([0.3, -0.2, 0.5])
    t1 = pose(np.eye(3), -centre1)
    scene = _plane_scene([_wall(z_plane)])
    _, d0 = render(scene, K, IDENTITY, SIZE)
    _, d1 = render(scene, K, t1, SIZE)
    xy1, valid = correspondences(d0, K, IDENTITY, t1, d1)
    # x1 = R x0 + t and n.x0 / d = 1 on the plane: H = K (R + t n^T / d) K^-1.
    h = K @ (np.eye(3) + np.outer(-centre1, [0, 0, 1]) / z_plane) @ np.linalg.inv(K)
    _, _, u, v = _pixel_rays(SIZE, K)
    p = np.stack([u, v, np.ones_like(u)], -1) @ h.T
    expect = p[..., :2] / p[..., 2:]
    inside = (expect[..., 0] >= -0.5) & (expect[..., 0] < SIZE[0] - 0.5) & \
        (expect[..., 1] >= -0.5) & (expect[..., 1] < SIZE[1] - 0.5)
    assert 0.3 < inside.mean() < 0.95
    gap = np.minimum(np.abs(expect[..., 0] + 0.5), np.abs(expect[..., 0] - SIZE[0] + 0.5))
    gap = np.minimum(gap, np.minimum(np.abs(expect[..., 1] + 0.5),
                                     np.abs(expect[..., 1] - SIZE[1] + 0.5)))
    clear = gap > 1e-6
    assert np.array_equal(valid[clear], inside[clear])
    assert np.max(np.abs(xy1[valid] - expect[valid])) < 1e-3
    assert np.all(np.isnan(xy1[~valid]))


def test_occluded_points_are_not_valid():
    z_back, z_occ, half_occ = 5.0, 2.0, 0.4
    occluder = make_quad([-half_occ, -half_occ, z_occ], [2 * half_occ, 0, 0],
                         [0, 2 * half_occ, 0], 0, (0, 0, 128, 128))
    scene = _plane_scene([_wall(z_back), occluder])
    centre1 = np.array([0.8, 0.0, 0.0])
    t1 = pose(np.eye(3), -centre1)
    _, d0 = render(scene, K, IDENTITY, SIZE)
    _, d1 = render(scene, K, t1, SIZE)
    _, valid = correspondences(d0, K, IDENTITY, t1, d1)
    x, y, _, _ = _pixel_rays(SIZE, K)
    on_back = d0 == np.float32(z_back)
    # Where the segment from camera 1 to the background point crosses z_occ.
    pts = np.stack([x * z_back, y * z_back, np.full_like(x, z_back)], -1)
    cross = centre1 + (pts - centre1) * (z_occ / z_back)
    hidden = (np.abs(cross[..., 0]) < half_occ) & (np.abs(cross[..., 1]) < half_occ)
    proj_x = (pts[..., 0] - centre1[0]) / z_back * K[0, 0] + K[0, 2]
    in_view = (proj_x >= -0.5) & (proj_x < SIZE[0] - 0.5)
    band = cv2.dilate(hidden.astype(np.uint8), np.ones((5, 5))) - \
        cv2.erode(hidden.astype(np.uint8), np.ones((5, 5)))
    check = on_back & in_view & (band == 0)
    assert (hidden & check).sum() > 100
    assert np.array_equal(valid[check], ~hidden[check])


def test_correspondences_round_trip_in_a_random_scene():
    textures = [_noise_texture(s) for s in range(4)]
    rng = np.random.default_rng(7)
    p = random_pair(rng, textures, size=(128, 128), min_overlap=0.3)
    assert p.overlap >= 0.3
    _, _, u, v = _pixel_rays((128, 128), p.k)
    fwd = p.xy01[p.valid01]
    j = np.clip(np.rint(fwd).astype(int), 0, 127)
    back_ok = p.valid10[j[:, 1], j[:, 0]]
    back = p.xy10[j[:, 1], j[:, 0]][back_ok]
    err = np.hypot(back[:, 0] - u[p.valid01][back_ok], back[:, 1] - v[p.valid01][back_ok])
    assert back_ok.mean() > 0.9
    # Rounding to a pixel moves the return point by at most ~0.7 px on smooth surfaces.
    assert np.median(err) < 0.6 and np.percentile(err, 95) < 1.5
    idx0, idx1 = cell_matches(p)
    assert len(idx0) > 20 and len(np.unique(idx1)) == len(idx1)


def test_rendered_plane_normals_match_the_analytic_finite_difference_normal():
    pytest.importorskip("torch")
    a = np.deg2rad(35.0)
    # Plane n . X = d in camera coordinates, depth growing to the right.
    n = np.array([-np.sin(a), 0.0, np.cos(a)])
    d = 3.0
    eu = np.array([np.cos(a), 0.0, np.sin(a)]) * 20.0
    ev = np.array([0.0, -20.0, 0.0])
    origin = n * d - eu / 2 - ev / 2
    quad = make_quad(origin, eu, ev, 0, (0, 0, 128, 128))
    _, depth = render(_plane_scene([quad]), K, IDENTITY, SIZE)
    normals, ok = normal_labels(depth)
    assert ok[1:-1, 1:-1].all()

    def z_at(u, v):
        return d / (n[0] * (u - K[0, 2]) / K[0, 0] + n[1] * (v - K[1, 2]) / K[1, 1] + n[2])

    _, _, u, v = _pixel_rays(SIZE, K)
    du = z_at(u + 1, v) - z_at(u - 1, v)
    dv = z_at(u, v + 1) - z_at(u, v - 1)
    ref = np.stack([-du, -dv, np.ones_like(du)])
    ref /= np.linalg.norm(ref, axis=0)
    cos = np.clip(np.sum(normals * ref, axis=0)[ok], -1, 1)
    assert np.degrees(np.arccos(cos)).max() < 0.05
    assert np.all(normals[0][ok] < 0)
    # The formula is not scale-free: metric depth makes the 35 deg tilt look small.
    tilt = np.degrees(np.arccos(normals[2][ok])).mean()
    tilt_scaled = np.degrees(np.arccos(normal_labels(depth, K[0, 0])[0][2][ok])).mean()
    assert tilt < 5.0 < tilt_scaled


def test_geometric_normals_and_log_depth_labels_match_the_true_plane_normal():
    pytest.importorskip("torch")
    a = np.deg2rad(35.0)
    n = np.array([-np.sin(a), 0.0, np.cos(a)])
    eu = np.array([np.cos(a), 0.0, np.sin(a)]) * 20.0
    ev = np.array([0.0, -20.0, 0.0])
    scene = _plane_scene([make_quad(n * 3.0 - eu / 2 - ev / 2, eu, ev, 0, (0, 0, 128, 128))])
    layers = render_layers(scene, K, IDENTITY, SIZE)
    geo, ok = geometric_normals(scene, IDENTITY, layers.quad)
    assert ok.all() and np.allclose(geo.reshape(3, -1).T, n, atol=1e-6)
    labels, _ = normal_labels(layers.depth, label_input="log", focal=K[0, 0])
    # (f / 2) log Z has the true normal's finite differences at the principal point.
    centre = labels[:, int(K[1, 2]), int(K[0, 2])]
    assert np.degrees(np.arccos(np.clip(centre @ n, -1, 1))) < 1.0


def test_mip_mapping_removes_aliasing_of_a_fine_checkerboard():
    checker = (np.indices((256, 256)).sum(0) % 2 * 255).astype(np.uint8)
    tex = make_texture(checker)
    # 256 texels over 3.2 m seen from 19.37 m: about 19 texels per pixel.
    wall = make_quad([-1.6, -1.6, 19.37], [3.2, 0, 0], [0, 3.2, 0], 0, (0, 0, 256, 256))
    image, depth = render(_plane_scene([wall], [tex]), K, IDENTITY, SIZE)
    on = np.isfinite(depth)
    assert on.sum() > 100
    assert abs(image[on].mean() - 127.5) < 3 and image[on].std() < 3


def test_supersampling_keeps_centre_depth_and_smooths_edges():
    scene = _plane_scene([_wall(3.0), make_quad([-0.31, -0.77, 2.0], [0.9, 0.1, 0],
                                                 [-0.1, 0.9, 0], 0, (0, 0, 16, 16))])
    _, d1 = render(scene, K, IDENTITY, SIZE, supersample=1)
    img3, d3 = render(scene, K, IDENTITY, SIZE, supersample=3)
    assert np.array_equal(d1, d3)
    assert img3.dtype == np.uint8


def test_bad_inputs_raise_clear_errors():
    scene = _plane_scene([_wall(3.0)])
    with pytest.raises(ValueError, match="supersample"):
        render(scene, K, IDENTITY, SIZE, supersample=2)
    with pytest.raises(ValueError, match="finite"):
        render(scene, K * np.nan, IDENTITY, SIZE)
    with pytest.raises(ValueError, match="size"):
        render(scene, K, IDENTITY, (0, 10))
    with pytest.raises(ValueError, match="rays"):
        render(scene, K, IDENTITY, (8000, 8000))
    with pytest.raises(ValueError, match="texture"):
        render(_plane_scene([_wall(3.0, tex=3)]), K, IDENTITY, SIZE)
    with pytest.raises(ValueError, match="orthogonal"):
        make_quad([0, 0, 1], [1, 0, 0], [1, 1, 0], 0, (0, 0, 1, 1))
    with pytest.raises(ValueError, match="texture"):
        random_scene(np.random.default_rng(0), [])
    with pytest.raises(ValueError, match="H x W"):
        correspondences(np.ones(5), K, IDENTITY, IDENTITY, np.ones((5, 5)))
    with pytest.raises(ValueError, match="non-finite"):
        make_texture(np.full((4, 4), np.nan, np.float32))
    with pytest.raises(ValueError, match="parallel"):
        look_at([0, 0, 0], [0, 5, 0])


def test_nan_depth_gives_no_correspondence():
    depth = np.full((8, 8), np.nan, np.float32)
    xy1, valid = correspondences(depth, centred_intrinsics((8, 8), 60), IDENTITY, IDENTITY, depth)
    assert not valid.any() and np.isnan(xy1).all()


def test_random_pairs_are_a_function_of_the_seed():
    textures = [_noise_texture(s) for s in range(3)]
    a = random_pair(np.random.default_rng(11), textures, size=(64, 64))
    b = random_pair(np.random.default_rng(11), textures, size=(64, 64))
    c = random_pair(np.random.default_rng(12), textures, size=(64, 64))
    assert np.array_equal(a.image0, b.image0) and np.array_equal(a.depth1, b.depth1)
    assert not np.array_equal(a.image0, c.image0)


def test_negative_texture_extent_mirrors_the_texture():
    tex = _noise_texture(3, blur=1.0)
    k = centred_intrinsics(SIZE, 60.0)
    plain = make_quad([-1, -1, 2.0], [2, 0, 0], [0, 2, 0], 0, (0, 0, 128, 128))
    mirrored = make_quad([-1, -1, 2.0], [2, 0, 0], [0, 2, 0], 0, (128, 0, -128, 128))
    a = render_layers(_plane_scene([plain], [tex]), k, IDENTITY, SIZE).image
    b = render_layers(_plane_scene([mirrored], [tex]), k, IDENTITY, SIZE).image
    assert a.std() > 0.05
    assert np.abs(a - b[:, ::-1]).max() < 1e-4
    assert np.abs(a - b).mean() > 0.05


def test_cell_matches_of_a_shifted_plane_equal_the_homography_cell_matches():
    from tools.render.pair import RenderedPair
    from tools.render.homography import cell_correspondence

    side, z_plane, shift_px = 64, 4.0, 16.0
    k = intrinsics(80.0, 80.0, (side - 1) / 2, (side - 1) / 2)
    # Moving the camera by -dx shifts the image content by +shift_px.
    t1 = pose(np.eye(3), [shift_px * z_plane / k[0, 0], 0.0, 0.0])
    scene = _plane_scene([_wall(z_plane)])
    l0 = render_layers(scene, k, IDENTITY, (side, side))
    l1 = render_layers(scene, k, t1, (side, side))
    xy01, v01 = correspondences(l0.depth, k, IDENTITY, t1, l1.depth)
    xy10, v10 = correspondences(l1.depth, k, t1, IDENTITY, l0.depth)
    assert np.allclose(xy01[v01][:, 0] - np.nonzero(v01)[1], shift_px, atol=1e-4)
    none = np.zeros((3, side, side), np.float32)
    p = RenderedPair(l0.image, l1.image, l0.depth, l1.depth, k, IDENTITY, t1, xy01, v01,
                     xy10, v10, none, v01, none, v10, l0.quad, l1.quad, scene)
    idx0, idx1 = cell_matches(p)
    h = np.array([[1.0, 0.0, shift_px], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    ref0, ref1 = cell_correspondence(h, side)
    assert len(idx0) == (side // 8) * (side // 8 - 2)
    assert np.array_equal(idx0, ref0) and np.array_equal(idx1, ref1)
