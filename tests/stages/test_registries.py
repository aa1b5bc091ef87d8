"""Values that pick an implementation are checked against the registry that dispatches on them."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from cowvla.config.compose import compose, validate
from cowvla.errors import UserError
from cowvla.stages.registry import CHOICES
from tests.conftest import run_cli


@pytest.mark.parametrize("key", list(CHOICES))
def test_a_value_no_registry_implements_is_one_line(key, smoke_overrides):
    cfg = compose(smoke_overrides)
    OmegaConf.update(cfg, key, "nope")
    with pytest.raises(UserError) as info:
        validate(cfg)
    assert str(info.value) == f"{key}=nope: expected one of {', '.join(CHOICES[key])}"


def test_sweep_checks_choices_before_hydra_starts(tmp_path):
    result = run_cli("sweep", "lambda_grid", "-m", "pretrain.layout=nope", f"paths.root={tmp_path}")
    assert result.returncode == 2 and "pretrain.layout=nope: expected one of latent" in result.stderr
    assert list(tmp_path.iterdir()) == []
