"""The tabletop's scripted expert as an evaluation policy (`cowvla.evaluation.policies` re-exports it)."""

from __future__ import annotations

import numpy as np

from cowvla.envs.privileged import ReadsEnvironment
from cowvla.envs.tabletop.expert import ScriptedExpert


class ScriptedPolicy(ReadsEnvironment):
    """The tabletop's scripted expert as a policy (privileged: it reads the environment's state).

    Parameters:
        seed, noise, perturb_prob, perturb_scale: as for `ScriptedExpert`; the *executed*
            actions are returned, so perturbations, if any, take effect.
    """

    def __init__(self, seed: int = 0, noise: float = 0.1, perturb_prob: float = 0.0, perturb_scale: float = 0.5):
        self._expert = ScriptedExpert(seed, noise=noise, perturb_prob=perturb_prob, perturb_scale=perturb_scale)

    def act(self, obs: object) -> np.ndarray:
        return self._expert.act(self._env)[1]
