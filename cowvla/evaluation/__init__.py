"""Closed-loop evaluation: the policy contract, reference policies, the batched evaluator,
success statistics (Wilson intervals) and rollout videos."""

from cowvla.envs.tabletop.scripted_policy import ScriptedPolicy
from cowvla.evaluation.evaluator import EpisodeRecord, EvalResult, evaluate
from cowvla.evaluation.policies import (
    ChunkPolicy, ExpertChunkPolicy, OpenLoopChunks, Policy, PrivilegedPolicy, RandomPolicy, ReplayPolicy,
)
from cowvla.evaluation.stats import wilson_interval

__all__ = [
    "ChunkPolicy", "EpisodeRecord", "EvalResult", "ExpertChunkPolicy", "OpenLoopChunks", "Policy", "PrivilegedPolicy", "RandomPolicy", "ReplayPolicy", "ScriptedPolicy",
    "evaluate", "wilson_interval",
]
