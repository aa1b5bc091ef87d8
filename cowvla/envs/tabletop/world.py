"""The table's state and dynamics, vectorised over a batch of environments.

Top-down and two-dimensional on purpose: an action is ``(dx, dy, grip)`` in [-1, 1], so
``ACTION_DIM = 3``. ``dx, dy`` move the end effector by up to ``MAX_STEP`` table units
(3.8 px at 64 px) and ``grip > 0`` closes the gripper. A closed, empty gripper takes the nearest
object within ``GRASP_RADIUS`` (a tolerant, magnetic grasp); opening it puts the object down
where it is. Closing near the button presses it (it stays pressed).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

ACTION_DIM = 3
MAX_STEP = 0.06  # table units per step at |action| = 1
# 6.4 px at 64 px: forgiving (one VQ token spans 8 px), yet below the 0.15 between objects.
GRASP_RADIUS = 0.1
PRESS_RADIUS = 0.07
EE_LOW, EE_HIGH = 0.04, 0.96  # the end effector stays over the table
# Slots of the batched arrays (unused ones are padding).
MAX_OBJECTS = 4
MAX_RECEPTACLES = 3
MAX_SUBGOALS = 2
GOAL_NONE, GOAL_PLACE, GOAL_PRESS = 0, 1, 2


class _Batched:
    """Dataclass of arrays whose first axis is the environment; batches concatenate."""

    @classmethod
    def concat(cls, parts: list) -> "_Batched":
        return cls(**{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(cls)})


@dataclass
class WorldState(_Batched):
    """Everything that can change during an episode (plus the static receptacles).

    Parameters:
        ee: ``(B, 2)`` end-effector position, table units.
        closed: ``(B,)`` gripper closed.
        held: ``(B,)`` slot of the object in the gripper, -1 for none.
        obj_pos: ``(B, K, 2)`` object centres.
        obj_kind: ``(B, K)`` index into ``catalog.OBJECT_NAMES``, -1 for an empty slot.
        obj_z: ``(B, K)`` drawing order; an object put down is drawn above the others.
        rec_pos: ``(B, R, 2)`` receptacle centres.
        rec_kind: ``(B, R)`` index into ``catalog.RECEPTACLES``, -1 for an empty slot.
        button_pos: ``(B, 2)`` button centre.
        has_button: ``(B,)`` whether the scene has a button.
        pressed: ``(B,)`` button pressed.
    """

    ee: np.ndarray
    closed: np.ndarray
    held: np.ndarray
    obj_pos: np.ndarray
    obj_kind: np.ndarray
    obj_z: np.ndarray
    rec_pos: np.ndarray
    rec_kind: np.ndarray
    button_pos: np.ndarray
    has_button: np.ndarray
    pressed: np.ndarray


@dataclass
class Goals(_Batched):
    """Each environment's success predicates, resolved for its initial state.

    Parameters:
        kind: ``(B, G)`` ``GOAL_NONE`` (always true), ``GOAL_PLACE`` or ``GOAL_PRESS``.
        obj: ``(B, G)`` object slot to place.
        center: ``(B, G, 2)`` region centre (ignored when stacking: the base object's centre).
        half: ``(B, G, 2)`` region half-extents (radius twice for a circle).
        circle: ``(B, G)`` circular (else box) region.
        ref: ``(B, G)`` slot of the object to stack on, -1 for a fixed region.
    """

    kind: np.ndarray
    obj: np.ndarray
    center: np.ndarray
    half: np.ndarray
    circle: np.ndarray
    ref: np.ndarray


def goal_centers(state: WorldState, goals: Goals) -> np.ndarray:
    """``(B, G, 2)`` where each predicate's region is centred now: its fixed centre, or the
    current position of the object to stack on."""
    rows = np.arange(len(state.ee))[:, None]
    stacked = goals.ref >= 0
    return np.where(stacked[..., None], state.obj_pos[rows, np.maximum(goals.ref, 0)], goals.center)


def goal_status(state: WorldState, goals: Goals) -> np.ndarray:
    """``(B, G)`` bool: which predicates hold now. Placing counts once the object is released."""
    rows = np.arange(len(state.ee))[:, None]
    pos = state.obj_pos[rows, goals.obj]  # (B, G, 2)
    stacked = goals.ref >= 0
    d = pos - goal_centers(state, goals)
    inside = np.where(goals.circle, (d**2).sum(-1) <= goals.half[..., 0] ** 2, (np.abs(d) <= goals.half).all(-1))
    held = state.held[:, None]
    placed = inside & (held != goals.obj) & (~stacked | (held != goals.ref))
    return np.where(goals.kind == GOAL_PLACE, placed, np.where(goals.kind == GOAL_PRESS, state.pressed[:, None], True))


def apply_actions(state: WorldState, actions: np.ndarray, active: np.ndarray) -> None:
    """Advance the ``active`` environments one step in place; the others stay frozen."""
    a = np.clip(actions, -1.0, 1.0)
    rows = np.arange(len(state.ee))
    state.ee = np.where(active[:, None], np.clip(state.ee + a[:, :2] * MAX_STEP, EE_LOW, EE_HIGH), state.ee)
    closed = np.where(active, a[:, 2] > 0, state.closed)
    state.closed = closed

    release = active & ~closed & (state.held >= 0)
    state.obj_z[rows[release], state.held[release]] = state.obj_z.max(1)[release] + 1
    held = np.where(release, -1, state.held)

    near_button = state.has_button & (np.linalg.norm(state.ee - state.button_pos, axis=1) < PRESS_RADIUS)
    state.pressed = state.pressed | (active & closed & near_button)

    # Grasping needs no open-to-closed transition: arriving with the gripper already closed
    # still picks the object up, which forgives a policy that closes a step early.
    dist = np.linalg.norm(state.obj_pos - state.ee[:, None], axis=2)  # (B, K)
    dist[state.obj_kind < 0] = np.inf
    nearest = dist.argmin(1)
    grab = active & closed & (held < 0) & (dist[rows, nearest] < GRASP_RADIUS)
    held = np.where(grab, nearest, held)
    state.held = held

    carry = held >= 0
    state.obj_pos[rows[carry], held[carry]] = state.ee[carry]  # the object snaps into the fingers
