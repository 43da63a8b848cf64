"""The paper's policy network trunk (App. L, Table 1) as a Stable-Baselines3 features extractor.

The only module of the games package that imports torch and stable-baselines3.
"""

from __future__ import annotations

import gymnasium
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from ..errors import ConfigError

__all__ = ["PaperCNN"]


class PaperCNN(BaseFeaturesExtractor):
    """Table 1: conv 32 (8×8, stride 4) -> conv 64 (4×4, stride 2) -> conv 64 (2×2, stride 1)
    -> fully connected 512, ReLU after every layer. The policy/value heads (the last row of
    Table 1, ``|A|`` outputs) are added by SB3 on top.

    Args:
        observation_space: a channel-first image ``Box`` ``[C, H, W]`` (C = 4 stacked frames).
        features_dim: width of the fully connected layer (512 in the paper).

    Input ``[N, C, H, W]`` uint8 pixels are scaled to [0, 1] by SB3's preprocessing (set
    ``normalize_images=False`` in the policy kwargs if the frames are already floats).
    """

    def __init__(self, observation_space: gymnasium.spaces.Box, features_dim: int = 512) -> None:
        shape = getattr(observation_space, "shape", None)
        if shape is None or len(shape) != 3:
            raise ConfigError(
                f"PaperCNN: the observation space must be a [C, H, W] image Box, got {observation_space}"
            )
        if int(features_dim) < 1:
            raise ConfigError(f"PaperCNN: 'features_dim' must be >= 1, got {features_dim}")
        super().__init__(observation_space, int(features_dim))
        channels = int(shape[0])
        self.cnn = nn.Sequential(
            nn.Conv2d(channels, 32, kernel_size=8, stride=4),
            nn.ReLU(),
            nn.Conv2d(32, 64, kernel_size=4, stride=2),
            nn.ReLU(),
            nn.Conv2d(64, 64, kernel_size=2, stride=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            flat = int(self.cnn(torch.zeros((1, *shape))).shape[1])
        self.linear = nn.Sequential(nn.Linear(flat, int(features_dim)), nn.ReLU())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        """``[N, C, H, W]`` float -> ``[N, features_dim]``."""
        return self.linear(self.cnn(observations))
