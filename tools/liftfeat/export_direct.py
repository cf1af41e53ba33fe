"""The normal head's full-resolution step, written for tract's direct convolution.

tract 0.23 runs a 3x3 convolution as a direct filter along W
(``DirectSpatialConv``, four output channels per pass) only when input
channels x 9 <= 64; wider ones become lazy im2col + a matrix product, whose
row tile is mostly padding when there are few output channels. The last step
of the normal head has two such convolutions at full resolution:
``upsampleDc.conv`` (16 -> 8) and ``convDepc`` (24 -> 3; 8 x 8 tile for 3
rows). Here each is written as a sum of convolutions over input-channel
chunks of at most :data:`DIRECT_MAX_INPUTS` channels, and ``convDepc`` reads
its two inputs directly instead of their concatenation. Same arithmetic up to
the order of the sums (BENCHMARKS.md "Direct convolutions for the
full-resolution normal step").
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from . import layers
from .heads import NORM_EPS
from .layers import LEAKY_SLOPE

#: Most input channels of one partial convolution: tract's direct kernel
#: takes at most 64 inputs per output point, 7 x 9 = 63.
DIRECT_MAX_INPUTS = 7
#: Output channels that tract's direct kernel computes in one pass.
DIRECT_OUTPUTS = 4
#: Padding of the 3x3 convolutions.
PADDING = 1


def channel_chunks(channels: int, most: int) -> list[tuple[int, int]]:
    """(start, width) of near-equal chunks of ``channels``, none wider than ``most``."""
    if channels <= 0 or most <= 0:
        raise ValueError(f"need positive sizes, got {channels} channels, at most {most}")
    count = -(-channels // most)
    base, extra = divmod(channels, count)
    chunks, start = [], 0
    for i in range(count):
        width = base + (1 if i < extra else 0)
        chunks.append((start, width))
        start += width
    return chunks


def folded(conv: torch.nn.Conv2d, bn: torch.nn.BatchNorm2d, outputs: slice = slice(None)):
    """Weight and bias of ``bn(conv(x))`` (eval mode) for the output channels ``outputs``."""
    scale = bn.weight[outputs] / torch.sqrt(bn.running_var[outputs] + bn.eps)
    bias = conv.bias[outputs] if conv.bias is not None else torch.zeros_like(scale)
    weight = conv.weight[outputs] * scale[:, None, None, None]
    return weight, (bias - bn.running_mean[outputs]) * scale + bn.bias[outputs]


def summed_conv(parts, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """3x3 ``conv2d(cat(parts), weight, bias)`` as a sum of convolutions over narrow chunks."""
    total, offset = None, 0
    for part in parts:
        channels = int(part.shape[1])
        for start, width in channel_chunks(channels, DIRECT_MAX_INPUTS):
            w = weight[:, offset + start: offset + start + width]
            chunk = part if width == channels else part[:, start: start + width]
            y = F.conv2d(chunk, w, bias=bias if total is None else None,
                         padding=PADDING)
            total = y if total is None else total + y
        offset += channels
    return total


def depth_head_forward(self, x):
    """DepthHead.forward with its full-resolution step in the direct form."""
    x = self._step(x, self.upsampleDa, self.convDepa, self.bnDepa)
    x = self._step(x, self.upsampleDb, self.convDepb, self.bnDepb)
    up = layers.upsample2x(x)
    dc = self.upsampleDc
    outputs = int(dc.conv.weight.shape[0])
    decoded = [
        F.leaky_relu(summed_conv([up], *folded(dc.conv, dc.bn, slice(o, o + DIRECT_OUTPUTS))), LEAKY_SLOPE)
        for o in range(0, outputs, DIRECT_OUTPUTS)
    ]
    normals = summed_conv([up, *decoded], *folded(self.convDepc, self.bnDepc))
    return F.normalize(F.leaky_relu(normals, LEAKY_SLOPE), p=2, dim=1, eps=NORM_EPS)
