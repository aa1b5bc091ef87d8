"""The ladder's reference policies learn: each overfits a handful of demos to success from
their own initial states, and saves and reloads itself unchanged."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cowvla.envs.tabletop import ACTION_DIM, STATE_DIM, STATE_SEGMENTS, collect_episodes, get_task
from cowvla.evaluation import evaluate
from cowvla.models.reference import PixelBC, PixelBCConfig, StateBC, StateBCConfig
from cowvla.models.reference.instruction import pad_text
from cowvla.policy.reference import PixelBCPolicy, StateBCPolicy
from cowvla.stages.fast import chunks_at_every_step
from cowvla.data.frames import to_tensor

CHUNK = 10


class _Demos:
    """The few chunk targets `chunks_at_every_step` reads (its `LeRobotDataset` interface)."""

    def __init__(self, episodes):
        self.episode_lengths = np.array([e.length for e in episodes])
        self._actions = [e.actions for e in episodes]

    def actions(self, e):
        return self._actions[e]


def _text(instruction: str) -> list[int]:
    return [ord(c) % 64 for c in instruction]  # a fixed, deterministic id per character


def _overfit(model, inputs: torch.Tensor, text_ids: torch.Tensor, targets: torch.Tensor, steps: int, lr: float) -> None:
    torch.manual_seed(0)
    optimizer = torch.optim.AdamW(model.parameters(), lr=lr)
    for _ in range(steps):
        i = torch.randint(0, len(targets), (64,))
        loss = (model(inputs[i], text_ids[i]) - targets[i]).abs().mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()


@pytest.fixture(scope="module")
def demos():
    task = get_task("object", 0)
    episodes = collect_episodes([task], 4, seed=7, image_size=32, progress=False)
    targets = torch.from_numpy(chunks_at_every_step(_Demos(episodes), CHUNK))
    text_ids = pad_text([_text(task.instruction)] * len(targets))
    return task, episodes, targets, text_ids


def _success_from_demo_states(policy, task, episodes) -> float:
    result = evaluate(policy, ["object"], len(episodes), image_size=32, progress=False,
                      initial_states={task.global_index: [e.seed for e in episodes]}, task_indices={"object": [0]})
    return result.average()["success"]


@pytest.mark.parametrize("encoder", ["mlp", "entities"])
def test_state_bc_overfits_four_demos_to_success(demos, encoder):
    task, episodes, targets, text_ids = demos
    states = torch.from_numpy(np.concatenate([e.env_state for e in episodes]))
    assert states.shape[1] == STATE_DIM
    torch.manual_seed(0)
    model = StateBC(StateBCConfig(chunk_len=CHUNK, action_dim=ACTION_DIM, text_vocab=64, state_dim=STATE_DIM, hidden=256,
                                  encoder=encoder, segments=[[slots, width] for _, slots, width in STATE_SEGMENTS],
                                  entity_dim=64, entity_layers=1))
    untrained = _success_from_demo_states(StateBCPolicy(model, _text), task, episodes)
    _overfit(model.train(), states, text_ids, targets, steps=600, lr=2e-3)
    assert untrained == 0.0
    assert _success_from_demo_states(StateBCPolicy(model, _text), task, episodes) >= 0.75


@pytest.mark.slow
def test_pixel_bc_overfits_four_demos_to_success(demos):
    task, episodes, targets, text_ids = demos
    frames = to_tensor(np.concatenate([e.frames for e in episodes]))
    torch.manual_seed(0)
    model = PixelBC(PixelBCConfig(chunk_len=CHUNK, action_dim=ACTION_DIM, text_vocab=64, image_size=32, width=16,
                                  keypoints=8, hidden=128))
    untrained = _success_from_demo_states(PixelBCPolicy(model, _text), task, episodes)
    _overfit(model.train(), frames, text_ids, targets, steps=1500, lr=3e-3)
    assert untrained == 0.0
    assert _success_from_demo_states(PixelBCPolicy(model, _text), task, episodes) >= 0.5


@pytest.mark.parametrize("make", [
    lambda: StateBC(StateBCConfig(state_dim=STATE_DIM, hidden=32, depth=2)),
    lambda: StateBC(StateBCConfig(state_dim=STATE_DIM, hidden=32, depth=2, encoder="entities", entity_dim=16,
                                  entity_layers=1, segments=[[slots, width] for _, slots, width in STATE_SEGMENTS])),
    lambda: PixelBC(PixelBCConfig(image_size=32, width=8, keypoints=4, hidden=32, groups=2)),
])
def test_reference_policies_save_and_load_themselves(make, tmp_path):
    model = make().eval()
    model.save_pretrained(tmp_path)
    assert (tmp_path / "config.json").is_file() and (tmp_path / "model.safetensors").is_file()
    loaded = type(model).from_pretrained(tmp_path).eval()
    assert loaded.config == model.config
    text = pad_text([[1, 2, 3], [4]])
    x = torch.randn(2, STATE_DIM) if isinstance(model, StateBC) else torch.rand(2, 3, 32, 32) * 2 - 1
    torch.testing.assert_close(loaded(x, text), model(x, text), rtol=0, atol=0)
