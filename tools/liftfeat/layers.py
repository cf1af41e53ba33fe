"""Convolutional building blocks named as in the authors' state_dict."""

import torch
from torch import nn
import torch.nn.functional as F

#: Negative slope of every LeakyReLU of the network.
LEAKY_SLOPE = 0.1
#: Spatial size of every convolution kernel.
KERNEL = 3
#: Upsampling factor of the decoder steps.
UP_FACTOR = 2


def conv3x3(c_in: int, c_out: int, bias: bool = True) -> nn.Conv2d:
    """3x3 convolution, stride 1, padding 1."""
    return nn.Conv2d(c_in, c_out, KERNEL, stride=1, padding=KERNEL // 2, bias=bias)


def upsample2x(x):
    """Bilinear x2 upsampling with align_corners=False."""
    return F.interpolate(x, scale_factor=UP_FACTOR, mode="bilinear", align_corners=False)


#: Weights of the near and far source sample of a x2 bilinear output sample.
NEAR, FAR = 0.75, 0.25


def _upsample2x_axis(x, dim: int):
    """x2 bilinear (align_corners=False) along one axis, edges clamped."""
    n = x.shape[dim]
    before = torch.cat([x.narrow(dim, 0, 1), x.narrow(dim, 0, n - 1)], dim)
    after = torch.cat([x.narrow(dim, 1, n - 1), x.narrow(dim, n - 1, 1)], dim)
    even = FAR * before + NEAR * x
    odd = NEAR * x + FAR * after
    shape = list(x.shape)
    shape[dim] = UP_FACTOR * n
    return torch.stack([even, odd], dim + 1).reshape(shape)


def upsample2x_separable(x):
    """:func:`upsample2x` as slices, weighted sums and an interleave.

    Output ``2i`` samples the source at ``i - 1/4`` and ``2i + 1`` at
    ``i + 1/4``, clamped at the edges: the same values up to rounding
    (1.2e-7 on unit inputs). tract runs this form about 4x faster than its
    Resize, which took 15 % of the network at VGA.
    """
    return _upsample2x_axis(_upsample2x_axis(x, 3), 2)


class UpsampleLayer(nn.Module):
    """Bilinear x2 -> conv3x3(c -> c/2, bias) -> BatchNorm(affine) -> LeakyReLU(0.1)."""

    def __init__(self, channels: int):
        super().__init__()
        self.conv = conv3x3(channels, channels // 2)
        self.bn = nn.BatchNorm2d(channels // 2)

    def forward(self, x):
        """Upsample and halve the channels."""
        return F.leaky_relu(self.bn(self.conv(upsample2x(x))), LEAKY_SLOPE)


class BaseLayer(nn.Module):
    """conv3x3 (no bias) -> BatchNorm(affine=False) -> optional ReLU.

    The submodule is called ``layer`` (a Sequential) so that the state_dict
    keys are ``layer.0.weight`` and ``layer.1.running_*``.
    """

    def __init__(self, c_in: int, c_out: int, activation: bool = True):
        super().__init__()
        parts = [conv3x3(c_in, c_out, bias=False), nn.BatchNorm2d(c_out, affine=False)]
        if activation:
            parts.append(nn.ReLU())
        self.layer = nn.Sequential(*parts)

    def forward(self, x):
        """Apply conv, norm and activation."""
        return self.layer(x)
