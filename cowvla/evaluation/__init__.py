"""Closed-loop evaluation: the policy contract, reference policies, the batched evaluator,
success statistics (Wilson intervals) and rollout videos."""

from cowvla.evaluation.evaluator import EpisodeRecord, EvalResult, evaluate
from cowvla.evaluation.policies import (
    ExpertChunkPolicy, Policy, PrivilegedPolicy, RandomPolicy, ReplayPolicy, ScriptedPolicy,
)
from cowvla.evaluation.stats import wilson_interval

__all__ = [
    "EpisodeRecord", "EvalResult", "ExpertChunkPolicy", "Policy", "PrivilegedPolicy", "RandomPolicy", "ReplayPolicy", "ScriptedPolicy",
    "evaluate", "wilson_interval",
]
