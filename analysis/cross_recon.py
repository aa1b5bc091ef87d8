"""Cross-reconstruction heatmaps: where does injecting another clip's motion latent change pixels?

Reproduces the Cross-Recon figures (main text `fig:motion_structure_heatmap`, appendix
`fig:motion_vis_libero` / `fig:motion_vis_bridge`): three rows of six sampled frames (Structure,
Motion, Cross-Recon with a motion heatmap overlaid) and a summary column with the mean and max
per-frame absolute difference |Cross-Recon − Structure| and the end-effector trajectory estimated
from the changed regions. Beyond the paper, the claim "the highlighted areas follow the robot arm"
becomes numbers: `trajectory_error` against a known end-effector path, and `mask_fraction` (share
of all change inside an arm mask) against `shuffled_mask_baseline` (the same mask at random
positions), with `sign_test` saying whether the demos beat their baselines more often than chance.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from omegaconf import DictConfig
from scipy.stats import binomtest

from ._figure import FigureFiles, check_frames, new_figure, save_figure, show_image
from .base import Written, write_json
from .clips import demo_clips, replay_arm_masks
from .sources import LMEInputs, find_lme


@dataclass(frozen=True)
class TrajectoryError:
    """Euclidean pixel error between an estimated and a true ``(T, 2)`` path."""

    mean: float
    max: float


@dataclass
class CrossRecon:
    """Difference statistics of one cross-reconstruction.

    Parameters:
        diff: ``(T, H, W)`` float32 per-frame |Cross-Recon − Structure|, averaged over RGB (0–255).
        mean_map: ``(H, W)`` mean of ``diff`` over time.
        max_map: ``(H, W)`` max of ``diff`` over time.
        trajectory: ``(T, 2)`` estimated end-effector position (x, y) in pixels; NaN where a
            frame has no change.
        sampled: indices of the frames shown in the figure.
    """

    diff: np.ndarray
    mean_map: np.ndarray
    max_map: np.ndarray
    trajectory: np.ndarray
    sampled: np.ndarray


def sample_indices(n_total: int, n: int = 6) -> np.ndarray:
    """``n`` evenly spaced frame indices from 0 to ``n_total − 1`` inclusive."""
    return np.linspace(0, n_total - 1, n).round().astype(int)


def difference_maps(cross: np.ndarray, structure: np.ndarray) -> np.ndarray:
    """``(T, H, W, 3)`` uint8 pair → ``(T, H, W)`` float32 absolute difference, mean over channels."""
    if cross.shape != structure.shape:
        raise ValueError(f"cross-recon {cross.shape} and structure {structure.shape} clips differ in shape")
    return np.abs(cross.astype(np.float32) - structure.astype(np.float32)).mean(axis=-1)


def estimate_trajectory(diff: np.ndarray, percentile: float = 95.0) -> np.ndarray:
    """Per frame, the difference-weighted centroid (x, y) of pixels at or above the percentile.

    Keeping only the top of the distribution ignores the faint global residue a decoder leaves
    everywhere, so the centroid tracks the strongly changed (moving) region.
    """
    steps, height, width = diff.shape
    ys, xs = np.mgrid[0:height, 0:width]
    trajectory = np.full((steps, 2), np.nan)
    for t, d in enumerate(diff):
        weights = np.where((d >= np.percentile(d, percentile)) & (d > 0), d, 0.0)
        total = weights.sum()
        if total > 0:
            trajectory[t] = (weights * xs).sum() / total, (weights * ys).sum() / total
    return trajectory


def trajectory_error(estimated: np.ndarray, truth: np.ndarray) -> TrajectoryError:
    """Mean and max Euclidean distance over frames where the estimate exists."""
    distance = np.linalg.norm(np.asarray(estimated, float) - np.asarray(truth, float), axis=1)
    distance = distance[~np.isnan(distance)]
    if len(distance) == 0:
        raise ValueError("no frame has an estimated position")
    return TrajectoryError(mean=float(distance.mean()), max=float(distance.max()))


def mask_fraction(diff_map: np.ndarray, mask: np.ndarray) -> float:
    """Fraction of the total absolute change that falls inside a boolean mask of the same shape:
    ``(H, W)`` for a summary map, ``(T, H, W)`` for per-frame change against per-frame masks."""
    if diff_map.shape != mask.shape:
        raise ValueError(f"difference map {diff_map.shape} and mask {mask.shape} differ in shape")
    total = float(diff_map.sum())
    if total == 0:
        raise ValueError("the difference map is all zero; there is no change to attribute")
    return float(diff_map[mask].sum()) / total


def dilate(mask: np.ndarray, radius: int) -> np.ndarray:
    """A boolean ``(H, W)`` or ``(T, H, W)`` mask grown by ``radius`` pixels in every direction
    (a square structuring element), frame by frame."""
    if radius < 0:
        raise ValueError(f"dilation radius must be >= 0, got {radius}")
    kernel = np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)
    frames = mask.reshape(-1, *mask.shape[-2:]).astype(np.uint8)
    return np.stack([cv2.dilate(frame, kernel) > 0 for frame in frames]).reshape(mask.shape)


def shuffled_mask_baseline(diff_map: np.ndarray, mask: np.ndarray, rng: np.random.Generator, n: int = 100) -> np.ndarray:
    """`mask_fraction` of ``n`` copies of the mask shifted (circularly) to random positions.

    A circular shift keeps the mask's shape and area, so the baseline is what an arm-shaped
    region would collect by chance. A ``(T, H, W)`` mask moves by one shift for all its frames,
    so the shifted region still moves the way the arm did, only somewhere else.
    """
    height, width = mask.shape[-2:]
    shifts = zip(rng.integers(0, height, n), rng.integers(0, width, n))
    return np.array([mask_fraction(diff_map, np.roll(mask, (dy, dx), axis=(-2, -1))) for dy, dx in shifts])


@dataclass(frozen=True)
class SignTest:
    """How many of ``n`` demos have an arm fraction above their own shuffled-mask mean, and the
    one-sided binomial p-value of that many or more if each were a coin flip."""

    wins: int
    n: int
    p_value: float


def sign_test(fractions: np.ndarray, baselines: np.ndarray) -> SignTest:
    """Paired one-sided sign test of ``fractions > baselines``; pairs with a NaN are left out.

    Each demo is compared with its own baseline because demos differ in arm area and in how
    evenly the decoder spreads change, so a pooled mean hides whether most demos beat chance.
    """
    fractions, baselines = np.asarray(fractions, float), np.asarray(baselines, float)
    if fractions.shape != baselines.shape:
        raise ValueError(f"{fractions.shape} fractions against {baselines.shape} baselines")
    defined = ~(np.isnan(fractions) | np.isnan(baselines))
    n = int(defined.sum())
    if n == 0:
        raise ValueError("no demo has both an arm fraction and a baseline")
    wins = int((fractions[defined] > baselines[defined]).sum())
    return SignTest(wins, n, float(binomtest(wins, n, 0.5, alternative="greater").pvalue))


def heatmap_overlay(frame: np.ndarray, diff_map: np.ndarray, vmax: float, alpha: float = 0.5) -> np.ndarray:
    """Blend a JET heatmap of ``diff_map`` (scaled to ``[0, vmax]``) onto an RGB uint8 frame."""
    scaled = np.clip(diff_map / vmax, 0, 1) if vmax > 0 else np.zeros_like(diff_map)
    heat = cv2.applyColorMap((scaled * 255).astype(np.uint8), cv2.COLORMAP_JET)
    heat = cv2.cvtColor(heat, cv2.COLOR_BGR2RGB)  # OpenCV colour maps are BGR
    return cv2.addWeighted(frame, 1 - alpha, heat, alpha, 0)


def analyze_cross_recon(
    structure: np.ndarray, cross: np.ndarray, n_frames: int = 6, percentile: float = 95.0
) -> CrossRecon:
    """Difference maps, their mean/max summaries and the estimated trajectory of one clip pair."""
    diff = difference_maps(check_frames(cross, "cross"), check_frames(structure, "structure"))
    return CrossRecon(
        diff=diff,
        mean_map=diff.mean(axis=0),
        max_map=diff.max(axis=0),
        trajectory=estimate_trajectory(diff, percentile),
        sampled=sample_indices(len(diff), n_frames),
    )


def plot_cross_recon(
    structure: np.ndarray,
    motion: np.ndarray,
    cross: np.ndarray,
    out_dir: str | Path,
    n_frames: int = 6,
    percentile: float = 95.0,
    stem: str = "cross_recon",
) -> FigureFiles:
    """3 rows × ``n_frames`` columns (Structure, Motion, Cross-Recon + heatmap) + summary column.

    The summary column holds the mean map, the max map and the estimated trajectory drawn over
    the max map. The CSV has one row per frame of the clip: position, change statistics and
    whether the frame is shown.
    """
    motion = check_frames(motion, "motion")
    result = analyze_cross_recon(structure, cross, n_frames, percentile)
    vmax = float(result.diff.max())  # one scale for all frames, so heat is comparable across time
    fig = new_figure(1.6 * (n_frames + 1), 1.7 * 3)
    axes = fig.subplots(3, n_frames + 1, squeeze=False)
    for col, t in enumerate(result.sampled):
        show_image(axes[0, col], structure[t], f"t={t}")
        show_image(axes[1, col], motion[t])
        show_image(axes[2, col], heatmap_overlay(cross[t], result.diff[t], vmax))
    for row, name in enumerate(("Structure", "Motion", "Cross-Recon")):
        axes[row, 0].set_ylabel(name, fontsize=8)
    summary = axes[:, n_frames]
    for ax, image, title in ((summary[0], result.mean_map, "mean |Δ|"), (summary[1], result.max_map, "max |Δ|")):
        ax.imshow(image, cmap="jet")
        ax.set_title(title, fontsize=8)
    summary[2].imshow(result.max_map, cmap="gray")
    x, y = result.trajectory.T
    summary[2].plot(x, y, color="lime", lw=1.5)
    summary[2].scatter(x, y, c=np.arange(len(x)), cmap="viridis", s=8, zorder=3)
    summary[2].set_title("trajectory", fontsize=8)
    for ax in summary:
        ax.set_xticks([])
        ax.set_yticks([])
    data = pd.DataFrame(
        dict(
            frame=np.arange(len(result.diff)),
            shown=np.isin(np.arange(len(result.diff)), result.sampled),
            x=x,
            y=y,
            mean_abs_diff=result.diff.mean(axis=(1, 2)),
            max_abs_diff=result.diff.max(axis=(1, 2)),
        )
    )
    return save_figure(fig, data, out_dir, stem)


# --- cowvla analyze ----------------------------------------------------------------------

DESCRIPTION = 'structure of a still frame + motion of a demo clip; heatmap vs the arm (Fig. 4)'


find = find_lme


def run(cfg: DictConfig, inputs: LMEInputs, out: Path) -> Written:
    """Fig. 4 on demos: structure = a demo's first clip frame held still, motion = the clip itself.

    The change is measured as |Cross-Recon − the extractor's reconstruction of the structure
    clip|: both decode the same z_s and differ only in z_m, so the decoder's own error (blur,
    colour shift), which |Cross-Recon − Structure input| would spread over every pixel, cancels.
    The figure uses the same baseline (its Structure row is that reconstruction) so its heatmap,
    trajectory and numbers agree. The fractions against the raw input and against the
    structure-only decode are kept in the CSV for comparison.

    ``mask_fraction`` compares frame by frame: the change in frame t against frame t's arm region
    (the arm at t and at the clip's start), with a shuffled baseline that moves the whole region
    sequence by one random shift. ``clip_mask_fraction`` is the coarser time-averaged version
    (mean change map against every pixel the arm covers in the clip), whose large mask makes
    chance high. ``truth_mask_fraction`` is the same share for the true change (the motion clip
    against its first frame held still): the ceiling of ``mask_fraction``. ``mask_fraction_1px``
    grows the region by one pixel, to tell a blurred arm from change where nothing moved.
    """
    rng = np.random.default_rng(cfg.analysis.seed)
    demos, windows, steps, motion, structure, dec = demo_clips(cfg, inputs)
    masks = replay_arm_masks(demos, [e for e, _, _ in windows], inputs.data.manifest["config"]["benchmark"])
    height, width = motion.shape[2:4]
    rows = []
    for b, ((e, t0, path), mask) in enumerate(zip(windows, masks)):
        result = analyze_cross_recon(dec["structure_recon"][b], dec["cross"][b])
        # Frame t of the cross-recon differs from the still structure clip where the arm is at t
        # (it appears) and where it was at the clip's start (it leaves): that is frame t's arm region.
        region = mask[t0 + steps] | mask[t0][None]
        arm = mask[t0 + steps].any(axis=0)  # every pixel the arm covers during the clip
        truth = demos.state(e)[t0 + steps]
        shuffled = np.atleast_1d(_safe(shuffled_mask_baseline, result.diff, region, rng))  # [NaN]: no change
        shuffled_clip = np.atleast_1d(_safe(shuffled_mask_baseline, result.mean_map, arm, rng))
        # The ground truth's own share (the clip against its first frame held still) is what a
        # perfect extractor reaches; the share one pixel around the region is what a blur
        # around a well-placed arm adds. Change beyond both lies where nothing moved.
        truth_diff = difference_maps(motion[b], structure[b])
        row = dict(episode=e, start=t0, ee_path_px=path, mask_area=float(region.mean()),
                   mask_fraction=_safe(mask_fraction, result.diff, region),
                   truth_mask_fraction=_safe(mask_fraction, truth_diff, region),
                   mask_fraction_1px=_safe(mask_fraction, result.diff, dilate(region, 1)),
                   shuffled_mean=float(shuffled.mean()), shuffled_p95=float(np.percentile(shuffled, 95)),
                   clip_mask_area=float(arm.mean()), clip_mask_fraction=_safe(mask_fraction, result.mean_map, arm),
                   clip_shuffled_mean=float(shuffled_clip.mean()))
        # Motion swap: the demo decoded with demo b-1's motion. Where it differs from the demo's
        # own reconstruction, one arm should leave and the other appear: both arms' regions.
        p = (b - 1) % len(windows)
        swap = analyze_cross_recon(dec["recon"][b], dec["motion_swap"][b]).diff
        swap_region = mask[t0 + steps] | masks[p][windows[p][1] + steps]
        swap_shuffled = np.atleast_1d(_safe(shuffled_mask_baseline, swap, swap_region, rng))
        row.update(swap_mask_area=float(swap_region.mean()), swap_mask_fraction=_safe(mask_fraction, swap, swap_region),
                   swap_shuffled_mean=float(swap_shuffled.mean()), swap_abs_change=float(swap.mean()))
        for name, base in (("vs_input", structure[b]), ("vs_structure_only", dec["structure_only"][b])):
            row[f"mask_fraction_{name}"] = _safe(mask_fraction, analyze_cross_recon(base, dec["cross"][b]).diff, region)
        try:
            error = trajectory_error(result.trajectory, truth)
            row.update(traj_err_mean=error.mean, traj_err_max=error.max)
        except ValueError:  # no frame changed at all: nothing to track
            row.update(traj_err_mean=np.nan, traj_err_max=np.nan)
        row.update(static_guess_err=float(np.linalg.norm(truth - truth[0], axis=1).mean()),
                   centre_guess_err=float(np.linalg.norm(truth - [(width - 1) / 2, (height - 1) / 2], axis=1).mean()))
        rows.append(row)
    table = pd.DataFrame(rows)
    shown = int(np.argmax(table["ee_path_px"]))
    figure = plot_cross_recon(dec["structure_recon"][shown], motion[shown], dec["cross"][shown], out)
    per_demo = out / "cross_recon_demos.csv"
    table.to_csv(per_demo, index=False)
    metrics = {k: float(table[k].mean()) for k in table.columns if k not in ("episode", "start")}
    metrics["n_demos"] = len(table)
    try:
        test = sign_test(table["mask_fraction"], table["shuffled_mean"])
        metrics.update(beats_shuffled=test.wins / test.n, sign_test_p=test.p_value)
    except ValueError:  # no demo changed at all: nothing to test
        metrics.update(beats_shuffled=np.nan, sign_test_p=np.nan)
    summary = write_json(out / "cross_recon.json", {"mean": metrics, "shown_episode": int(table["episode"][shown]),
                                                     "baseline": "structure_recon", "lme": str(inputs.lme.path)})
    return Written([figure.png, figure.csv, per_demo, summary], metrics)


def _safe(fn, *args):
    """``fn(*args)``, or NaN where the numbers are undefined (no change at all, no estimate)."""
    try:
        return fn(*args)
    except ValueError:
        return np.nan
