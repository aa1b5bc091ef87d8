"""Clips for the extractor figures: which windows to take, how to encode them, and the ground
truth of a demo (end-effector track from the dataset, arm masks from replaying it).

A clip is ``(f, H, W, 3)`` uint8 on the analysis side and ``(B, 3, f, H, W)`` in [-1, 1] on the
extractor's side; `to_clips` / `from_clips` convert between the two.
"""

from __future__ import annotations

import numpy as np
import torch
from omegaconf import DictConfig

from .base import at_least
from .sources import LMEInputs
from cowvla.artifacts import Artifact
from cowvla.data.frames import to_tensor, to_uint8
from cowvla.data.lerobot import LeRobotDataset
from cowvla.envs.tabletop import ScriptedExpert, TabletopVecEnv, all_tasks
from cowvla.errors import UserError
from cowvla.models.lme.vidtwin import LatentMotionExtractor, LMEEncoding
from cowvla.stages.data import split_seed
from cowvla.stages.lme import load_extractor
from cowvla.training.loop import pick_device


ENCODE_BATCH = 16


def clip_steps(extractor: LatentMotionExtractor, lme: Artifact) -> np.ndarray:
    """``(f,)`` frame offsets of one clip: the extractor's f frames at the stride it trained on."""
    stride = int(lme.manifest["config"]["lme"].get("clip_stride", 1))
    return np.arange(extractor.config.num_frames) * stride


def evenly(n_total: int, n: int) -> np.ndarray:
    """Up to ``n`` distinct indices spread evenly over ``range(n_total)``, ends included."""
    if n_total <= 0 or n <= 0:
        return np.zeros(0, dtype=np.int64)
    return np.unique(np.linspace(0, n_total - 1, min(n, n_total)).round().astype(np.int64))


def spread_windows(lengths: np.ndarray, span: int, n: int) -> np.ndarray:
    """``(M, 2)`` (episode, start) of about ``n`` windows of ``span`` frames, evenly over episodes
    and, inside each episode, evenly over its possible starts (M ≤ n)."""
    valid = np.flatnonzero(lengths >= span)
    if len(valid) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    per_episode = int(np.ceil(n / len(valid)))
    rows = [(e, t) for e in valid for t in evenly(int(lengths[e]) - span + 1, per_episode)]
    rows = np.asarray(rows, dtype=np.int64)
    return rows[evenly(len(rows), n)]


def most_moving_start(ee: np.ndarray, steps: np.ndarray) -> tuple[int, float]:
    """The start whose clip ``ee[start + steps]`` has the longest end-effector path, and that length."""
    starts = np.arange(len(ee) - steps[-1])
    points = ee[starts[:, None] + steps[None]]  # (S, f, 2)
    path = np.linalg.norm(np.diff(points, axis=1), axis=-1).sum(axis=1)
    best = int(np.argmax(path))
    return int(starts[best]), float(path[best])


def demo_windows(demos: LeRobotDataset, steps: np.ndarray, n: int) -> list[tuple[int, int, float]]:
    """(episode, start, path length) for up to ``n`` demos spread over the split, each at the
    clip where its arm moves most; demos shorter than a clip are left out."""
    long_enough = np.flatnonzero(demos.episode_lengths > steps[-1])
    return [(int(e), *most_moving_start(demos.state(int(e)), steps)) for e in long_enough[evenly(len(long_enough), n)]]


def to_clips(frames: np.ndarray, device: torch.device | str = "cpu") -> torch.Tensor:
    """uint8 ``(B, f, H, W, 3)`` → ``(B, 3, f, H, W)`` in [-1, 1]."""
    return to_tensor(frames).movedim(1, 2).to(device)  # (B, f, 3, H, W) -> (B, 3, f, H, W)


def from_clips(clips: torch.Tensor) -> np.ndarray:
    """``(B, 3, f, H, W)`` in [-1, 1] → uint8 ``(B, f, H, W, 3)``."""
    return to_uint8(clips.movedim(2, 1))


@torch.no_grad()
def encode(extractor: LatentMotionExtractor, frames: np.ndarray, device: torch.device | str) -> list[LMEEncoding]:
    """Posterior means of uint8 clips ``(B, f, H, W, 3)``, in batches of `ENCODE_BATCH`."""
    return [extractor.encode(to_clips(frames[i : i + ENCODE_BATCH], device)) for i in range(0, len(frames), ENCODE_BATCH)]


def motion_features(enc: LMEEncoding) -> np.ndarray:
    """``(B, f, d_m·(w_m + h_m))`` per-frame motion features: z_m^h and z_m^w flattened per frame."""
    per_frame = [z.permute(0, 2, 1, 3).flatten(2) for z in (enc.z_m_h, enc.z_m_w)]  # (B, d_m, f, s) -> (B, f, d_m·s)
    return torch.cat(per_frame, dim=-1).float().cpu().numpy()


def replay_arm_masks(demos: LeRobotDataset, episodes: list[int], benchmark: dict) -> list[np.ndarray]:
    """``(T, H, W)`` bool arm masks of demos, re-rendered by running the scripted expert again.

    Replaying a demo's recorded actions does not reproduce it: they are the expert's clean labels,
    while DART perturbations changed what was executed (`ScriptedExpert.act`). The expert draws
    an episode's variety from (expert seed, episode seed, task) alone, so rerunning it with the
    data stage's expert seed and perturbation probability (``benchmark`` is the data artifact's
    ``benchmark`` config) replays every demo exactly; each replayed frame is checked against the
    recorded one.
    """
    tasks = all_tasks()
    recorded = [demos.episode(e) for e in episodes]
    env = TabletopVecEnv([tasks[ep.task_index] for ep in recorded], demos.image_shape[0], benchmark.get("clutter", 1.0))
    expert = ScriptedExpert(split_seed(benchmark["seed"], "demos"), perturb_prob=benchmark["perturb_prob"])
    obs = env.reset([ep.seed for ep in recorded])
    images, masks = [obs.image], [obs.arm_mask]
    while not env.done.all():
        _, executed = expert.act(env)
        obs, _, _ = env.step(executed)
        images.append(obs.image)
        masks.append(obs.arm_mask)
    images, masks = np.stack(images, 1), np.stack(masks, 1)  # (B, T_max, H, W[, 3])
    for b, (e, ep) in enumerate(zip(episodes, recorded)):
        if images.shape[1] < ep.length or not np.array_equal(images[b, : ep.length], ep.frames):
            raise RuntimeError(f"replaying demo {e} (seed {ep.seed}) does not reproduce its frames, so its arm masks "
                               "would not match; has stages/data.py changed how it seeds the expert?")
    return [masks[b, : ep.length] for b, ep in enumerate(recorded)]


@torch.no_grad()
def demo_clips(cfg: DictConfig, inputs: LMEInputs):
    """The demos' most-moving clips, their static versions, and every decode the figures need."""
    at_least("analysis.n_demos", cfg.analysis.n_demos, 1)
    device = pick_device(cfg.device)
    extractor = load_extractor(inputs.lme.path, device)
    steps = clip_steps(extractor, inputs.lme)
    demos = LeRobotDataset(inputs.data.path / "demos")
    windows = demo_windows(demos, steps, cfg.analysis.n_demos)
    if not windows:
        raise UserError(f"{inputs.data.path / 'demos'}: no demo has the {steps[-1] + 1} frames of a clip")
    motion = np.stack([demos.frames(e, t + steps) for e, t, _ in windows])  # (B, f, H, W, 3)
    structure = np.repeat(motion[:, :1], len(steps), axis=1)  # first frame held for f frames
    partner = np.roll(motion, 1, axis=0)  # demo b's motion swap takes demo b-1's motion
    chunks = [decode_pairs(extractor, structure[i : i + ENCODE_BATCH], motion[i : i + ENCODE_BATCH],
                           partner[i : i + ENCODE_BATCH], device)
              for i in range(0, len(motion), ENCODE_BATCH)]
    decodes = {name: np.concatenate([c[name] for c in chunks]) for name in chunks[0]}
    return demos, windows, steps, motion, structure, decodes


def decode_pairs(extractor, structure: np.ndarray, motion: np.ndarray, partner: np.ndarray, device) -> dict[str, np.ndarray]:
    """Every decode of (structure clip, motion clip) pairs the figures use, as uint8 clips;
    ``motion_swap`` is the motion clip decoded with the motion of the ``partner`` clip."""
    enc_s = extractor.encode(to_clips(structure, device))
    enc_m = extractor.encode(to_clips(motion, device))
    enc_p = extractor.encode(to_clips(partner, device))
    decodes = {
        "cross": extractor.decode(enc_s.z_s, enc_m.z_m_h, enc_m.z_m_w),
        "structure_recon": extractor.decode(enc_s.z_s, enc_s.z_m_h, enc_s.z_m_w),
        "structure_only": extractor.decode_structure_only(enc_s.z_s),
        "recon": extractor.decode(enc_m.z_s, enc_m.z_m_h, enc_m.z_m_w),
        "motion_only": extractor.decode_motion_only(enc_m.z_m_h, enc_m.z_m_w),
        "s_recon": extractor.decode_structure_only(enc_m.z_s),
        "motion_swap": extractor.decode(enc_m.z_s, enc_p.z_m_h, enc_p.z_m_w),
    }
    return {name: from_clips(clips) for name, clips in decodes.items()}
