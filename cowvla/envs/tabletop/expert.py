"""The scripted expert: privileged, reactive, and varied from one episode to the next.

Each step it looks at the true state, takes the first predicate that does not hold yet, and
heads for the object (gripper open), the place point (object held) or the button. Because it
decides from the state alone it recovers from anything: a perturbed step, a dropped object.

Variety per episode: a speed per leg, a curved approach (the heading is rotated by an angle
that fades out near the target) and a random place point inside the region. Noise, as in
DART, goes only into the *executed* action: every step gets small Gaussian noise and, with
probability ``perturb_prob``, a larger perturbation, while the *label* stays the expert's
clean corrective action from the state reached. So demos visit states off the clean path and
show the way back, and the labels stay smooth: noisy labels would be unpredictable targets
and cost FAST tokens (their high-frequency DCT coefficients) that carry nothing.
"""

from __future__ import annotations

import numpy as np

from cowvla.envs.tabletop.env import TabletopVecEnv
from cowvla.envs.tabletop.world import ACTION_DIM, GOAL_PLACE, GOAL_PRESS, GRASP_RADIUS, MAX_STEP, MAX_SUBGOALS, PRESS_RADIUS

SPEED_RANGE = (0.65, 1.0)  # fraction of MAX_STEP, per leg
CURVE_MAX = 0.7  # radians of heading rotation far from the target
CURVE_FADE = 0.4  # table units: the rotation fades linearly inside this distance
# Place points lie in the inner part of a region, so noise cannot carry them out of it.
CIRCLE_INNER, RECT_INNER, STACK_INNER = 0.45, 0.6, 0.015
# Close or open when the next position is this close (fractions of the grasp/press radius).
GRASP_AT, PRESS_AT, RELEASE_AT = 0.4 * GRASP_RADIUS, 0.4 * PRESS_RADIUS, 0.02


class ScriptedExpert:
    """Privileged scripted policy for any batch of tabletop tasks.

    Parameters:
        seed: base seed; an episode's variety is drawn from (seed, env seed, task), so it does
            not depend on which other episodes share the batch.
        noise: std of the Gaussian noise added to the motion part of every executed action
            (action units).
        perturb_prob: per-step probability of a DART perturbation.
        perturb_scale: std of the perturbation noise added to the executed action.
    """

    def __init__(self, seed: int, noise: float = 0.1, perturb_prob: float = 0.0, perturb_scale: float = 0.5):
        if noise < 0 or perturb_scale < 0:
            raise ValueError(f"noise {noise} and perturb_scale {perturb_scale} must be >= 0")
        if not 0.0 <= perturb_prob <= 1.0:
            raise ValueError(f"perturb_prob {perturb_prob} out of range; expected 0..1")
        self.seed, self.noise, self.perturb_prob, self.perturb_scale = seed, noise, perturb_prob, perturb_scale
        self._reset_id: int | None = None

    def act(self, env: TabletopVecEnv) -> tuple[np.ndarray, np.ndarray]:
        """``(label_actions, executed_actions)``, each ``(B, ACTION_DIM)`` float32."""
        if env.state is None:
            raise RuntimeError("the expert needs an environment that has been reset")
        if env.reset_id != self._reset_id:
            self._plan(env)
        st, goals = env.state, env.goals
        rows = np.arange(env.num_envs)
        g = np.argmax(~env.goal_status(), axis=1)  # first predicate that does not hold
        kind, obj = goals.kind[rows, g], goals.obj[rows, g]
        carrying = st.held == obj
        target = np.where(carrying[:, None], self._place_point(env, rows, g), st.obj_pos[rows, obj])
        target = np.where((kind == GOAL_PRESS)[:, None], st.button_pos, target)
        leg = (carrying & (kind == GOAL_PLACE)).astype(int)

        delta = target - st.ee
        dist = np.linalg.norm(delta, axis=1)
        heading = np.arctan2(delta[:, 1], delta[:, 0]) + self._curve[rows, g, leg] * np.clip(dist / CURVE_FADE, 0, 1)
        length = np.minimum(self._speed[rows, g, leg] * MAX_STEP, dist)
        move = length[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)
        miss = np.linalg.norm(target - (st.ee + move), axis=1)
        # A wrongly held object (grabbed after a perturbation) is let go before the next grasp.
        grasp = (miss < GRASP_AT) & (st.held < 0)
        close = np.where(kind == GOAL_PRESS, miss < PRESS_AT, np.where(carrying, miss >= RELEASE_AT, grasp))

        label = np.empty((env.num_envs, ACTION_DIM))
        label[:, :2] = move / MAX_STEP
        label[:, 2] = np.where(close, 1.0, -1.0)
        executed = np.empty_like(label)
        for b, rng in enumerate(self._rngs):
            executed[b] = label[b]
            executed[b, :2] += rng.normal(0.0, self.noise, 2)
            if rng.random() < self.perturb_prob:
                executed[b] += rng.normal(0.0, self.perturb_scale, ACTION_DIM)
        return np.clip(label, -1, 1).astype(np.float32), np.clip(executed, -1, 1).astype(np.float32)

    def _plan(self, env: TabletopVecEnv) -> None:
        """Draw every environment's per-episode variety."""
        self._reset_id = env.reset_id
        self._rngs = [np.random.default_rng([self.seed, int(s), t.global_index]) for s, t in zip(env.seeds, env.tasks)]
        shape = (MAX_SUBGOALS, 2)
        self._speed = np.stack([r.uniform(*SPEED_RANGE, shape) for r in self._rngs])  # (B, G, leg)
        self._curve = np.stack([r.uniform(-CURVE_MAX, CURVE_MAX, shape) for r in self._rngs])
        # A unit-disk offset per predicate, scaled to the region when used.
        radius = np.stack([np.sqrt(r.uniform(0, 1, MAX_SUBGOALS)) for r in self._rngs])
        angle = np.stack([r.uniform(0, 2 * np.pi, MAX_SUBGOALS) for r in self._rngs])
        self._offset = radius[..., None] * np.stack([np.cos(angle), np.sin(angle)], axis=-1)  # (B, G, 2)
        self._start = env.state.obj_pos.copy()

    def _place_point(self, env: TabletopVecEnv, rows: np.ndarray, g: np.ndarray) -> np.ndarray:
        """Where predicate ``g`` puts its object: ``(B, 2)``."""
        goals, st = env.goals, env.state
        center, half, ref = goals.center[rows, g], goals.half[rows, g], goals.ref[rows, g]
        offset = self._offset[rows, g]
        circle = center + CIRCLE_INNER * half * offset
        # Into a box: the inner point nearest the object's start, jittered, for a short path.
        start = self._start[rows, goals.obj[rows, g]]
        inner = RECT_INNER * half
        box = np.clip(start + 0.15 * offset, center - inner, center + inner)
        stack = st.obj_pos[rows, np.maximum(ref, 0)] + STACK_INNER * offset
        point = np.where(goals.circle[rows, g][:, None], circle, box)
        return np.where((ref >= 0)[:, None], stack, point)
