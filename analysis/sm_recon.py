"""Structure/motion reconstructions: what each half of the disentangled latent decodes to.

Reproduces Fig. 3 (`fig:motion_vis_S_D_latent`): for two frames t1, t2, the original (Orig.),
the full reconstruction (Recon.), the decode of the motion latent alone (M. Recon.) and of the
structure latent alone (S. Recon.). The CSV adds what the paper leaves to the eye: each panel's
PSNR against the original and its mean absolute difference from it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from ._figure import FigureFiles, check_frames, new_figure, psnr, save_figure, show_image
from .base import Written
from .clips import demo_clips
from .sources import LMEInputs, find_lme


COLUMNS = ("Orig.", "Recon.", "M. Recon.", "S. Recon.")


def plot_sm_recon(
    original: np.ndarray,
    recon: np.ndarray,
    motion_only: np.ndarray,
    structure_only: np.ndarray,
    out_dir: str | Path,
    frames: tuple[int, int] = (0, -1),
    stem: str = "sm_recon",
) -> FigureFiles:
    """Grid with rows t1, t2 and columns Orig. / Recon. / M. Recon. / S. Recon.

    All four clips are ``(T, H, W, 3)`` uint8 and aligned frame by frame; ``frames`` picks t1, t2
    (negative indices count from the end).
    """
    clips = [check_frames(c, name) for c, name in zip((original, recon, motion_only, structure_only), COLUMNS)]
    if len({c.shape for c in clips}) != 1:
        raise ValueError(f"clips differ in shape: {[c.shape for c in clips]}")
    steps = [t % len(original) for t in frames]
    fig = new_figure(1.8 * len(COLUMNS), 1.9 * len(steps))
    axes = fig.subplots(len(steps), len(COLUMNS), squeeze=False)
    rows = []
    for r, t in enumerate(steps):
        for c, (name, clip) in enumerate(zip(COLUMNS, clips)):
            show_image(axes[r, c], clip[t], name if r == 0 else None)
            mad = float(np.abs(clip[t].astype(np.float32) - original[t].astype(np.float32)).mean())
            rows.append(dict(frame=t, panel=name, psnr_db=psnr(clip[t], original[t]), mean_abs_diff=mad))
        axes[r, 0].set_ylabel(f"t{r + 1} (frame {t})", fontsize=8)
    return save_figure(fig, pd.DataFrame(rows), out_dir, stem)


# --- cowvla analyze ----------------------------------------------------------------------

DESCRIPTION = 'original / reconstruction / motion-only / structure-only of a clip (Fig. 3)'


find = find_lme


def run(cfg: DictConfig, inputs: LMEInputs, out: Path) -> Written:
    """Fig. 3 for the demo clip whose arm moves most: its first and last frames."""
    _, windows, _, motion, _, dec = demo_clips(cfg, inputs)
    b = int(np.argmax([path for *_, path in windows]))
    figure = plot_sm_recon(motion[b], dec["recon"][b], dec["motion_only"][b], dec["s_recon"][b], out, frames=(0, -1))
    data = pd.read_csv(figure.csv)
    metrics = {f"psnr_db/{panel}": float(v) for panel, v in data.groupby("panel")["psnr_db"].mean().items()
               if panel != "Orig."}
    metrics["episode"] = windows[b][0]
    return Written([figure.png, figure.csv], metrics)
