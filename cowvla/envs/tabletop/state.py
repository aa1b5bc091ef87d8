"""The privileged state vector: what the simulator knows, flattened for a state-based policy.

LeRobot calls this ``observation.environment_state``: information a real robot would not have
(every object's true position and identity, which predicates hold). The `state_bc` reference
policy reads it, so its success tells control and data apart from perception. Positions are
table units; every slot of the batched arrays is present, with zeros (and a zero presence
flag) in unused slots.

Layout, ``STATE_DIM`` values per environment:

- end effector ``(x, y)``, gripper closed, held slot one-hot (``MAX_OBJECTS + 1``, first = none);
- per object slot: position, position relative to the end effector, presence, kind one-hot;
- per receptacle slot: position, position relative to the end effector, kind one-hot;
- the button: position, relative position, presence, pressed;
- which of the task's ``MAX_SUBGOALS`` predicates hold now.
"""

from __future__ import annotations

import numpy as np

from cowvla.envs.tabletop.catalog import OBJECT_NAMES, RECEPTACLE_NAMES
from cowvla.envs.tabletop.world import MAX_OBJECTS, MAX_RECEPTACLES, MAX_SUBGOALS, Goals, WorldState, goal_status

# The same layout as entities, in order: (name, slots, values per slot). An object-wise
# policy reads the vector as one token per slot (`StateBC` with ``encoder="entities"``).
STATE_SEGMENTS = (
    ("robot", 1, 2 + 1 + (MAX_OBJECTS + 1)),
    ("object", MAX_OBJECTS, 2 + 2 + 1 + len(OBJECT_NAMES)),
    ("receptacle", MAX_RECEPTACLES, 2 + 2 + len(RECEPTACLE_NAMES)),
    ("button", 1, 2 + 2 + 1 + 1),
    ("predicates", 1, MAX_SUBGOALS),
)
STATE_DIM = sum(slots * width for _, slots, width in STATE_SEGMENTS)


def _one_hot(index: np.ndarray, size: int) -> np.ndarray:
    """``(..., size)``; a negative index (an empty slot) gives all zeros."""
    out = np.zeros(index.shape + (size,))
    valid = index >= 0
    out[valid, index[valid]] = 1.0
    return out


def privileged_state(state: WorldState, goals: Goals) -> np.ndarray:
    """``(B, STATE_DIM)`` float32, the layout in the module docstring."""
    B = len(state.ee)
    ee = state.ee
    objects = state.obj_kind >= 0  # (B, K)
    receptacles = state.rec_kind >= 0  # (B, R)
    button = state.has_button[:, None]
    parts = [
        ee, state.closed[:, None], _one_hot(state.held + 1, MAX_OBJECTS + 1),
        np.concatenate([state.obj_pos * objects[..., None], (state.obj_pos - ee[:, None]) * objects[..., None],
                        objects[..., None], _one_hot(state.obj_kind, len(OBJECT_NAMES))], axis=2).reshape(B, -1),
        np.concatenate([state.rec_pos * receptacles[..., None], (state.rec_pos - ee[:, None]) * receptacles[..., None],
                        _one_hot(state.rec_kind, len(RECEPTACLE_NAMES))], axis=2).reshape(B, -1),
        state.button_pos * button, (state.button_pos - ee) * button, button, state.pressed[:, None],
        goal_status(state, goals),
    ]
    return np.concatenate([np.asarray(p, dtype=np.float32).reshape(B, -1) for p in parts], axis=1)
