"""Evaluating a PyTorch policy over 25 seeded episodes, written as `harness run` writes a run:
`runs/python-close_box/episodes.csv` and its summary, comparable with a CLI run by
`harness compare runs/<cli run> runs/python-close_box`.

    python evaluate_torch_policy.py [OUT]

The policy here is a small untrained network on the front camera and the joint state (replace it
with yours); it acts in `ee_delta`, so the episodes run to the 200-step limit.
"""

import sys

import numpy as np
import torch

import harness


class TinyPolicy(torch.nn.Module):
    name = "tiny-torch"

    def __init__(self, action_dim):
        super().__init__()
        torch.manual_seed(0)
        self.vision = torch.nn.Sequential(
            torch.nn.Conv2d(3, 8, 5, stride=4), torch.nn.ReLU(), torch.nn.AdaptiveAvgPool2d(1),
            torch.nn.Flatten(),
        )
        self.head = torch.nn.Linear(8 + 8, action_dim)

    @torch.no_grad()
    def forward(self, obs, info):
        image = torch.from_numpy(obs["pixels"]["front"]).permute(2, 0, 1)[None].float() / 255.0
        state = torch.from_numpy(obs["agent_pos"])[None].float()
        action = 0.01 * torch.tanh(self.head(torch.cat([self.vision(image), state], dim=1)))[0]
        return np.append(action.numpy()[:-1], 1.0)  # small TCP moves, the gripper open


out = sys.argv[1] if len(sys.argv) > 1 else "runs/python-close_box"
table = harness.evaluate(
    TinyPolicy(action_dim=7), "close_box", out, trials=25, seed=0,
    action_mode="ee_delta", cameras=("front",),
)
print(table)
