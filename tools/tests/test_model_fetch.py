"""The data fetcher keeps training and evaluation files apart (no network)."""

import pytest

from tools.data import fetch


def test_lists_parse_and_are_separated():
    train = fetch.read_list(fetch.TRAIN_LIST)
    evaluation = fetch.read_list(fetch.EVAL_LIST)
    assert len(train) == 51 and len(evaluation) == 35
    assert not any(fetch.is_eval_only(r) for r in train)
    assert all(fetch.is_eval_only(r) for r in evaluation)
    assert all(r["sha256_16"] != fetch.UNKNOWN for r in train + evaluation)
    paths = {(r["name"], r["path_in_package"]) for r in train}
    assert not paths & {(r["name"], r["path_in_package"]) for r in evaluation}


def test_bad_package_field_is_an_error():
    with pytest.raises(fetch.FetchError):
        fetch.parse_package("scikit-image 0.26.0")


@pytest.mark.parametrize("eval_mode", [False, True])
def test_mixed_list_is_refused(tmp_path, eval_mode):
    train = fetch.TRAIN_LIST.read_text().splitlines()
    evaluation = fetch.EVAL_LIST.read_text().splitlines()
    mixed = tmp_path / "mixed.tsv"
    mixed.write_text("\n".join([train[0], train[1], evaluation[1]]) + "\n")
    args = ["--list", str(mixed), "--out", str(tmp_path / "out")] + (["--eval"] if eval_mode else [])
    assert fetch.main(args) == 2
    assert not (tmp_path / "out").exists()


def test_check_detects_wrong_content(tmp_path):
    row = {"bytes": "3", "sha256_16": "ba7816bf8f01cfea"}  # sha256("abc")
    good = tmp_path / "f"
    good.write_bytes(b"abc")
    assert fetch.check(good, row)
    good.write_bytes(b"abd")
    assert not fetch.check(good, row)


def test_validation_list_is_apart_from_training_and_evaluation():
    val = fetch.read_list(fetch.VAL_LIST)
    assert len(val) == 32
    assert all(fetch.NESTED in r["path_in_package"] for r in val)
    assert not any(fetch.is_eval_only(r) for r in val)
    train = {(r["name"], r["path_in_package"]) for r in fetch.read_list(fetch.TRAIN_LIST)}
    assert not train & {(r["name"], r["path_in_package"]) for r in val}


@pytest.mark.parametrize("mode", [[], ["--val"]])
def test_training_and_validation_refuse_each_other(tmp_path, mode):
    train = fetch.TRAIN_LIST.read_text().splitlines()
    val = fetch.VAL_LIST.read_text().splitlines()
    mixed = tmp_path / "mixed.tsv"
    mixed.write_text("\n".join([train[0], train[1], val[1]]) + "\n")
    assert fetch.main(["--list", str(mixed), "--out", str(tmp_path / "out"), *mode]) == 2
    assert not (tmp_path / "out").exists()


def test_nested_members_are_read_from_an_inner_zip(tmp_path):
    import io
    import zipfile

    inner = io.BytesIO()
    with zipfile.ZipFile(inner, "w") as zf:
        zf.writestr("textures/a.png", b"A")
        zf.writestr("textures/b.png", b"B")
    package = {"base/t.pk3": inner.getvalue(), "plain.txt": b"P"}

    def outer_reader(_archive, wanted):
        return {k: v for k, v in package.items() if k in wanted}

    wanted = {"base/t.pk3::textures/a.png", "plain.txt", "base/t.pk3::textures/missing.png"}
    got = fetch.members_nested(tmp_path, wanted, outer_reader)
    assert got == {"base/t.pk3::textures/a.png": b"A", "plain.txt": b"P"}
    assert fetch.local_path(tmp_path, "pkg", "base/t.pk3::textures/a.png") == tmp_path / "pkg/base/t.pk3/textures/a.png"


def test_texture_rule_takes_colour_photographs_and_never_a_validation_texture(tmp_path):
    import io
    import zipfile

    import cv2
    import numpy as np

    from tools.data import textures

    rng = np.random.default_rng(0)
    busy = cv2.imencode(".png", rng.integers(0, 255, (300, 300), dtype=np.uint8))[1].tobytes()
    flat = cv2.imencode(".png", np.full((300, 300), 90, np.uint8))[1].tobytes()
    small = cv2.imencode(".png", rng.integers(0, 255, (100, 300), dtype=np.uint8))[1].tobytes()
    val = sorted(textures.validation_members())[0]
    archive = io.BytesIO()
    with zipfile.ZipFile(archive, "w") as zf:
        for name, data in [("textures/t/good.png", busy), ("textures/t/good_nm.png", busy),
                           ("textures/t/flat.png", flat), ("textures/t/small.png", small),
                           ("textures/t/notes.txt", b"x"), (val, busy)]:
            zf.writestr(name, data)
    assert textures.extract(archive.getvalue(), tmp_path, textures.validation_members()) == 1
    assert [p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.png")] == ["textures/t/good.png"]
    assert len(textures.validation_members()) == 32
