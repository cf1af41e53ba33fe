#!/usr/bin/env python3
"""Writes the small seed corpora of the fuzz targets into fuzz/corpus/<target>/.

    /path/to/python fuzz/make_corpus.py      # needs numpy, Pillow, onnx

Seeds: tiny images in every format the decoder knows, prefixes of the
seeded fixture model plus tiny ONNX graphs with LiftFeat's input and output
names, and a few random byte strings for the core targets. Every file is
generated here (no photos); each target's folder stays below 100 KB.
"""

import io
import pathlib
import random

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper
from PIL import Image

ROOT = pathlib.Path(__file__).resolve().parent
FIXTURE_MODEL = ROOT.parent / "tests/data/parity/seeded/liftfeat_seeded_128x160.onnx"
# Prefix lengths of the fixture model used as truncated-model seeds.
PREFIXES = (8, 64, 512, 4096, 16384)
# Input side of the tiny models (the smallest legal size).
SIDE = 32
CELL = 8
DESCRIPTOR_DIM = 64
KEYPOINT_CHANNELS = 65
NORMAL_CHANNELS = 3
OPSET = 13
RANDOM_SEEDS = 8
RANDOM_LEN = 256


def write(target, name, data):
    d = ROOT / "corpus" / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data)


def image_seeds():
    rng = np.random.default_rng(0)
    gray = rng.integers(0, 256, (6, 8), dtype=np.uint8)
    rgb = rng.integers(0, 256, (5, 3, 3), dtype=np.uint8)
    rgba = rng.integers(0, 256, (4, 4, 4), dtype=np.uint8)
    cases = {
        "gray.png": (Image.fromarray(gray), "PNG", {}),
        "rgb.png": (Image.fromarray(rgb), "PNG", {}),
        "rgba.png": (Image.fromarray(rgba), "PNG", {}),
        "gray16.png": (Image.fromarray(gray.astype(np.uint16) * 257), "PNG", {}),
        "palette.png": (Image.fromarray(rgb).convert("P"), "PNG", {}),
        "bilevel.png": (Image.fromarray(gray).convert("1"), "PNG", {}),
        "gray.jpg": (Image.fromarray(gray), "JPEG", {"quality": 50}),
        "rgb.jpg": (Image.fromarray(rgb), "JPEG", {"quality": 50}),
        "progressive.jpg": (Image.fromarray(rgb), "JPEG", {"progressive": True}),
        "gray.pgm": (Image.fromarray(gray), "PPM", {}),
        "rgb.ppm": (Image.fromarray(rgb), "PPM", {}),
    }
    encoded = {}
    for name, (img, fmt, opts) in cases.items():
        buf = io.BytesIO()
        img.save(buf, fmt, **opts)
        encoded[name] = buf.getvalue()
        write("image_decode", name, encoded[name])
    truncated_seeds(encoded)
    # ASCII and PAM variants the PNM decoder also reads.
    write("image_decode", "ascii.pgm", b"P2\n3 2\n255\n0 128 255\n10 20 30\n")
    write("image_decode", "ascii.pbm", b"P1\n4 2\n0 1 0 1\n1 0 1 0\n")
    write("image_decode", "gray.pam", b"P7\nWIDTH 2\nHEIGHT 2\nDEPTH 1\nMAXVAL 255\n"
          b"TUPLTYPE GRAYSCALE\nENDHDR\n\x00\x40\x80\xff")
    # A header that declares a huge image (must be refused before allocating).
    write("image_decode", "huge_header.pgm", b"P5\n100000 100000\n255\n\x00")


# Bytes of a PNG's IEND chunk (length, type, CRC) and of JPEG's EOI marker.
IEND_BYTES = 12
EOI_BYTES = 2


def truncated_seeds(encoded):
    """Truncated JPEG and PNG files, which `Image::decode` must refuse: half of
    each, and each without its last chunk or marker."""
    for name in ("rgb.jpg", "progressive.jpg", "rgb.png"):
        data = encoded[name]
        stem, ext = name.rsplit(".", 1)
        end = IEND_BYTES if ext == "png" else EOI_BYTES
        write("image_decode", f"{stem}_half.{ext}", data[: len(data) // 2])
        write("image_decode", f"{stem}_no_end.{ext}", data[:-end])


def checkpoint_seeds():
    """The first bytes of PyTorch checkpoints (zip and pickle), which are not ONNX."""
    write("model_load", "checkpoint_zip.pth", b"PK\x03\x04\x00\x00\x08\x00archive/data.pkl")
    write("model_load", "checkpoint_pickle.pth", b"\x80\x02}q\x00(X\x05\x00\x00\x00model")


def tiny_model(descriptor_dim=DESCRIPTOR_DIM, with_conv=True):
    """LiftFeat's names and shapes for a 32 x 32 input, from pooling and broadcasts."""
    cells = SIDE // CELL
    consts = {
        "d_gain": np.linspace(-1, 1, descriptor_dim, dtype=np.float32).reshape(1, -1, 1, 1),
        "k_gain": np.linspace(0, 2, KEYPOINT_CHANNELS, dtype=np.float32).reshape(1, -1, 1, 1),
        "n_w": np.ones((NORMAL_CHANNELS, 1, 3, 3), np.float32) / 9,
        "n_gain": np.ones((1, NORMAL_CHANNELS, 1, 1), np.float32),
    }
    nodes = [
        helper.make_node("AveragePool", ["image"], ["pooled"], kernel_shape=[CELL, CELL],
                         strides=[CELL, CELL]),
        helper.make_node("Mul", ["pooled", "d_gain"], ["descriptors"]),
        helper.make_node("Mul", ["pooled", "k_gain"], ["k0"]),
        helper.make_node("Relu", ["k0"], ["logits"]),
    ]
    if with_conv:
        nodes.append(helper.make_node("Conv", ["image", "n_w"], ["normals"], pads=[1, 1, 1, 1]))
    else:
        nodes.append(helper.make_node("Mul", ["image", "n_gain"], ["normals"]))
    dims = lambda c, s: [1, c, s, s]  # noqa: E731
    graph = helper.make_graph(
        nodes, "tiny",
        [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 1, "h", "w"])],
        [helper.make_tensor_value_info("descriptors", TensorProto.FLOAT, dims(descriptor_dim, cells)),
         helper.make_tensor_value_info("logits", TensorProto.FLOAT, dims(KEYPOINT_CHANNELS, cells)),
         helper.make_tensor_value_info("normals", TensorProto.FLOAT, dims(NORMAL_CHANNELS, SIDE))],
        [numpy_helper.from_array(v, k) for k, v in consts.items()],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)])
    model.ir_version = 8
    return model.SerializeToString()


def model_seeds():
    data = FIXTURE_MODEL.read_bytes()
    for n in PREFIXES:
        write("model_load", f"fixture_prefix_{n}.onnx", data[:n])
    write("model_load", "tiny_conv.onnx", tiny_model())
    write("model_load", "tiny_mul.onnx", tiny_model(with_conv=False))
    write("model_load", "tiny_128_channels.onnx", tiny_model(descriptor_dim=128, with_conv=False))
    checkpoint_seeds()


def random_seeds():
    rng = random.Random(0)
    for target in ("decode", "sampling", "matching"):
        for k in range(RANDOM_SEEDS):
            write(target, f"random_{k}", bytes(rng.randrange(256) for _ in range(RANDOM_LEN * (k + 1))))


if __name__ == "__main__":
    image_seeds()
    model_seeds()
    random_seeds()
