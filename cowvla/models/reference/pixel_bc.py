"""`PixelBC`: pixels + instruction → an action chunk, with spatial-softmax keypoints.

The convolutional trunk keeps a quarter-resolution feature map (16×16 at 64 px), FiLM by the
instruction picks what matters for the task, and a spatial softmax turns each keypoint
channel into an expected image position (Levine et al., 2016): positions of the arm and the
objects are what a pick-and-place policy needs, and global pooling would throw them away.
Two coordinate channels are appended to the input so the first layers know where they are.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from cowvla.models.keypoints import spatial_softmax
from cowvla.models.reference.config import PixelBCConfig
from cowvla.models.reference.instruction import InstructionEmbedding
from cowvla.models.pretrained import Pretrained


def _block(c_in: int, c_out: int, stride: int, groups: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1), nn.GroupNorm(groups, c_out), nn.GELU())


class PixelBC(Pretrained, nn.Module):
    """Keypoint CNN policy.

    Parameters:
        config: `PixelBCConfig`.

    ``forward(images (B, 3, H, W) in [-1, 1], text_ids (B, L)) -> (B, chunk_len, action_dim)``.
    """

    config_class = PixelBCConfig

    def __init__(self, config: PixelBCConfig):
        super().__init__()
        if config.image_size % 4:
            raise ValueError(f"PixelBCConfig.image_size={config.image_size}: expected a multiple of 4")
        self.config = config
        w, g = config.width, config.groups
        # Stride 2 first: full-resolution convolutions would cost most of the budget on a CPU.
        self.trunk = nn.Sequential(_block(5, w // 2, 2, g), _block(w // 2, w, 1, g), _block(w, 2 * w, 2, g), _block(2 * w, 2 * w, 1, g))
        self.text = InstructionEmbedding(config.text_vocab, config.text_dim)
        self.film = nn.Linear(config.text_dim, 4 * w)
        self.keypoints = nn.Conv2d(2 * w, config.keypoints, 1)
        self.head = nn.Sequential(
            nn.Linear(2 * config.keypoints + config.text_dim + 2 * w, config.hidden), nn.GELU(),
            nn.Linear(config.hidden, config.hidden), nn.GELU(),
            nn.Linear(config.hidden, config.chunk_len * config.action_dim),
        )
        coords = torch.linspace(-1, 1, config.image_size)
        yy, xx = torch.meshgrid(coords, coords, indexing="ij")
        self.register_buffer("coords", torch.stack([xx, yy])[None], persistent=False)  # (1, 2, H, W)

    def forward(self, images: torch.Tensor, text_ids: torch.Tensor) -> torch.Tensor:
        B = len(images)
        x = torch.cat([images, self.coords.expand(B, -1, -1, -1)], dim=1)
        h = self.trunk(x)  # (B, 2w, H/4, W/4)
        text = self.text(text_ids)
        gain, bias = self.film(text).chunk(2, dim=-1)
        h = h * (1 + gain[..., None, None]) + bias[..., None, None]
        feats = torch.cat([spatial_softmax(self.keypoints(h)), text, h.mean((2, 3))], dim=1)
        return self.head(feats).view(B, self.config.chunk_len, self.config.action_dim)

    def augment(self, images: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """Random translation by up to ``config.shift`` pixels (edge pixels repeated), one per batch."""
        s = self.config.shift
        if s == 0:
            return images
        H, W = images.shape[-2:]
        dx, dy = torch.randint(0, 2 * s + 1, (2,), generator=generator).tolist()
        return F.pad(images, (s, s, s, s), mode="replicate")[..., dy : dy + H, dx : dx + W]
