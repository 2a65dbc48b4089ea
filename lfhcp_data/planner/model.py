"""``MotionPlannerTransformer``: the paper's causal transformer planner (public ``LfD_2D/models.py``).

Per position t of a history of L steps (models.py:160-183):

    scan (720,) m -> Conv1d(1, 16, 5, pad 2) ReLU Conv1d(16, 32, 5, pad 2) ReLU AdaptiveMaxPool1d(1)
                  -> Linear(32, 256) -> LayerNorm                                   (models.py:52-61)
    + Linear(2, 256)(past action)                                                  (models.py:62, 171-173)
    + sinusoidal position, dropout 0.1                                             (models.py:5-20, 65)
    -> TransformerEncoder: 2 post-norm layers, d 256, 2 heads, FF 256, GELU, dropout 0.1, causal mask
                                                                                   (models.py:68-76, 175-176)
    concat goal MLP Linear(2, 64) ReLU Linear(64, 64), the same at every position   (models.py:79-83, 177-178)
    -> Linear(320, 128) GELU Dropout Linear(128, 128) GELU Dropout Linear(128, 2N)  (models.py:86-94)
    -> (N, 2) actions (v m/s, omega rad/s)

Module names are the public class's, so its state dict loads here (strip the wrapper's ``transformer.``
prefix, LfD_main.py:66). Unlike the public class (models.py:180-181), the output is (B, L, N, 2) for
every N, including N = 1.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.planner.scan_encoder import pooled_features

ACTION_DIM = 2  # v (m/s), omega (rad/s)
GOAL_DIM = 2  # unit vector to the plan's end, robot frame


class PositionalEncoding(nn.Module):
    """Adds the sinusoidal encoding of position t to x[:, t], then dropout (models.py:5-20).

    ``pe`` (max_len, d) is a persistent buffer, as in the public code, so state dicts match.
    """

    pe: torch.Tensor

    def __init__(self, d_model: int, dropout: float, max_len: int):
        super().__init__()
        self.dropout = nn.Dropout(p=dropout)
        position = torch.arange(max_len, dtype=torch.float).unsqueeze(1)
        div_term = torch.exp(torch.arange(0, d_model, 2).float() * (-math.log(10000.0) / d_model))
        pe = torch.zeros(max_len, d_model)
        pe[:, 0::2] = torch.sin(position * div_term)
        pe[:, 1::2] = torch.cos(position * div_term)
        self.register_buffer("pe", pe)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x (B, T, d) -> (B, T, d) with positions 0 .. T-1 added."""
        return self.dropout(x + self.pe[: x.size(1)].unsqueeze(0))


class MotionPlannerTransformer(nn.Module):
    """The planner f_theta: L scans, L past actions and one goal -> N future actions at every position.

    Built from a PlannerConfig (history, horizon and the sizes); about 0.87 M parameters with the
    paper's sizes at N = 5. Position t attends to positions 0 .. t only, so its output depends on
    scans and past actions up to t alone.
    """

    def __init__(self, config: PlannerConfig):
        super().__init__()
        self.history, self.horizon, self.embed_dim = config.history, config.horizon, config.embed_dim
        layers: list[nn.Module] = []
        in_channels = 1
        for out_channels in config.cnn_channels:
            layers += [
                nn.Conv1d(in_channels, out_channels, config.cnn_kernel, padding=config.cnn_kernel // 2),
                nn.ReLU(),
            ]
            in_channels = out_channels
        layers.append(nn.AdaptiveMaxPool1d(1))
        self.lidar_cnn = nn.Sequential(*layers)
        self.lidar_proj = nn.Linear(config.cnn_channels[-1], config.embed_dim)
        self.lidar_norm = nn.LayerNorm(config.embed_dim)
        self.cmd_projection = nn.Linear(ACTION_DIM, config.embed_dim)
        self.pos_encoder = PositionalEncoding(
            config.embed_dim, config.dropout, max_len=config.history + config.horizon + 5
        )
        encoder_layer = nn.TransformerEncoderLayer(
            d_model=config.embed_dim,
            nhead=config.heads,
            dim_feedforward=config.feedforward,
            dropout=config.dropout,
            activation="gelu",
            batch_first=True,
            norm_first=False,
        )
        self.transformer = nn.TransformerEncoder(
            encoder_layer, num_layers=config.layers, enable_nested_tensor=False
        )
        goal_width = config.embed_dim // 4
        self.goal_mlp = nn.Sequential(
            nn.Linear(GOAL_DIM, goal_width), nn.ReLU(), nn.Linear(goal_width, goal_width)
        )
        self.action_head = nn.Sequential(
            nn.Linear(config.embed_dim + goal_width, config.feedforward // 2),
            nn.GELU(),
            nn.Dropout(config.dropout),
            nn.Linear(config.feedforward // 2, config.embed_dim // 2),
            nn.GELU(),
            nn.Dropout(config.dropout),
            nn.Linear(config.embed_dim // 2, ACTION_DIM * config.horizon),
        )

    @property
    def convolutions(self) -> list[nn.Conv1d]:
        """The Conv1d layers of ``lidar_cnn``, in order."""
        return [layer for layer in self.lidar_cnn if isinstance(layer, nn.Conv1d)]

    def forward(self, scans: torch.Tensor, past_actions: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """scans (B, T, 720) float32 m, past_actions (B, T, 2) (v m/s, omega rad/s), goal (B, 2) unit
        vector, robot frame -> actions (B, T, N, 2): at position t, the N actions from step t + 1 on.

        T is the history L in training; any T <= L + N + 5 works (the encoding's length).
        """
        b, t, beams = scans.shape
        x = pooled_features(self.convolutions, scans.reshape(b * t, beams))  # = self.lidar_cnn(...), faster
        x = self.lidar_norm(self.lidar_proj(x).view(b, t, self.embed_dim))
        x = self.pos_encoder(x + self.cmd_projection(past_actions))
        causal = torch.triu(torch.ones(t, t, device=x.device, dtype=torch.bool), diagonal=1)
        x = self.transformer(x, mask=causal, is_causal=True)
        goal_seq = self.goal_mlp(goal).unsqueeze(1).expand(-1, t, -1)
        actions = self.action_head(torch.cat([x, goal_seq], dim=-1))
        return actions.view(b, t, self.horizon, ACTION_DIM)


def parameter_count(model: nn.Module) -> int:
    """Trainable parameters (buffers such as the positional encoding excluded)."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
