"""The LiftFeat network (MODEL.md sections 2-4).

``LiftFeat().state_dict()`` has exactly the 195 keys and shapes of
``tools/liftfeat/state_dict.tsv``, so an authors' checkpoint loads with
``load_state_dict(strict=True)``.

Decision: the input ``InstanceNorm2d(1)`` lives inside the network (and so
inside the exported graph). Callers give a 1-channel image in [0, 1]; the
3-channel mean and the /255 stay outside (see ``reference.preprocess``).
"""

from dataclasses import dataclass

import torch
from torch import nn
import torch.nn.functional as F

from .heads import NORM_EPS, DepthHead, DescriptorHead, KeypointHead
from .layers import UpsampleLayer, conv3x3
from .lifting import FeatureBoost, cells_of_normals, from_cells, to_cells

#: Channels of backbone stages 1..5.
STAGE_CHANNELS = (24, 24, 64, 64, 128)
#: Input sides must be multiples of this (five 2x2 poolings).
SIZE_MULTIPLE = 32
#: Instance-norm epsilon of the input normalisation.
INSTANCE_NORM_EPS = 1e-5
#: Width of the fine matcher's hidden layers.
FINE_HIDDEN = 512
#: Number of hidden Linear 512->512 layers of the fine matcher.
FINE_DEPTH = 3
#: The fine matcher predicts one of the 8x8 sub-cell offsets.
FINE_CLASSES = 64


def fine_matcher() -> nn.Sequential:
    """Training-only MLP: Linear 128->512, 3 x Linear 512->512, Linear 512->64.

    BatchNorm1d(affine=False) + ReLU between the Linears, so the Sequential
    indices are 0, 1, 3, 4, ..., 12 as in the authors' state_dict.
    """
    parts = [nn.Linear(2 * FINE_CLASSES, FINE_HIDDEN), nn.BatchNorm1d(FINE_HIDDEN, affine=False), nn.ReLU()]
    for _ in range(FINE_DEPTH):
        parts += [nn.Linear(FINE_HIDDEN, FINE_HIDDEN), nn.BatchNorm1d(FINE_HIDDEN, affine=False), nn.ReLU()]
    parts.append(nn.Linear(FINE_HIDDEN, FINE_CLASSES))
    return nn.Sequential(*parts)


@dataclass
class TrainOutputs:
    """Everything the losses need (B = batch, h, w = H/8, W/8).

    Attributes:
        raw: raw descriptors M, (B, 64, h, w)
        logits: keypoint logits K, (B, 65, h, w)
        normals: unit normals D, (B, 3, H, W)
        lifted: L2-normalised lifted descriptors R, (B, 64, h, w)
        lifted_cells: lifted descriptors before normalisation, (B, h*w, 64)
    """

    raw: torch.Tensor
    logits: torch.Tensor
    normals: torch.Tensor
    lifted: torch.Tensor
    lifted_cells: torch.Tensor


class LiftFeat(nn.Module):
    """LiftFeat: backbone, fusion, three heads, feature lifting, fine matcher."""

    def __init__(self):
        super().__init__()
        c1, c2, c3, c4, c5 = STAGE_CHANNELS
        self.norm = nn.InstanceNorm2d(1, eps=INSTANCE_NORM_EPS, affine=False)
        self.conv1a, self.conv1b = conv3x3(1, c1), conv3x3(c1, c1)
        self.conv2a, self.conv2b = conv3x3(c1, c2), conv3x3(c2, c2)
        self.conv3a, self.conv3b = conv3x3(c2, c3), conv3x3(c3, c3)
        self.conv4a, self.conv4b = conv3x3(c3, c4), conv3x3(c4, c4)
        self.conv5a, self.conv5b = conv3x3(c4, c5), conv3x3(c5, c5)
        self.upsample4 = UpsampleLayer(c4)
        self.upsample5 = UpsampleLayer(c5)
        self.conv_fusion45 = conv3x3(c4 + c5 // 2, c4)
        self.conv_fusion34 = conv3x3(c3 + c4 // 2, c3)
        self.keypoint_head = KeypointHead(c3)
        self.descriptor_head = DescriptorHead(c3)
        self.depth_head = DepthHead(c3)
        self.fine_matcher = fine_matcher()
        self.feature_boost = FeatureBoost()

    def backbone(self, x):
        """Normalised image (B, 1, H, W) -> fused features f (B, 64, H/8, W/8)."""
        stages = (
            (self.conv1a, self.conv1b),
            (self.conv2a, self.conv2b),
            (self.conv3a, self.conv3b),
            (self.conv4a, self.conv4b),
            (self.conv5a, self.conv5b),
        )
        outs = []
        for conv_a, conv_b in stages:
            x = F.max_pool2d(F.relu(conv_b(F.relu(conv_a(x)))), 2, 2)
            outs.append(x)
        x3, x4, x5 = outs[2:]
        x4 = self.conv_fusion45(torch.cat([x4, self.upsample5(x5)], dim=1))
        return self.conv_fusion34(torch.cat([x3, self.upsample4(x4)], dim=1))

    def forward_train(self, image) -> TrainOutputs:
        """Image (B, 1, H, W) in [0, 1] -> all intermediate outputs."""
        f = self.backbone(self.norm(image))
        raw = self.descriptor_head(f)
        logits = self.keypoint_head(f)
        normals = self.depth_head(f)
        cells = self.feature_boost(to_cells(raw), to_cells(cells_of_normals(normals)))
        lifted = F.normalize(from_cells(cells, raw), p=2, dim=1, eps=NORM_EPS)
        return TrainOutputs(raw, logits, normals, lifted, cells)

    def forward(self, image):
        """Image (1, 1, H, W) in [0, 1], H and W multiples of 32.

        Returns:
            (R, K, D): lifted unit descriptors (1, 64, H/8, W/8), keypoint
            logits (1, 65, H/8, W/8), unit normals (1, 3, H, W).
        """
        out = self.forward_train(image)
        return out.lifted, out.logits, out.normals


def load_checkpoint(path, map_location="cpu") -> LiftFeat:
    """Build a LiftFeat in eval mode from an authors'-format checkpoint.

    Accepts a plain state_dict, or a dict holding one under ``state_dict``
    or ``model`` (common training-script wrappers). Loads with strict=True.
    """
    state = torch.load(path, map_location=map_location, weights_only=True)
    for wrapper in ("state_dict", "model"):
        if isinstance(state, dict) and isinstance(state.get(wrapper), dict):
            state = state[wrapper]
    model = LiftFeat()
    model.load_state_dict(state, strict=True)
    return model.eval()
