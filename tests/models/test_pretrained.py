"""Every model family saves and loads itself: config.json + model.safetensors, same weights back."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import torch

from cowvla.config.compose import compose
from cowvla.models.lam import LAPA, LAPAConfig, VillaX, VillaXConfig
from cowvla.models.lme import LatentMotionExtractor, LMEConfig, WanConfig, WanVAE
from cowvla.models.pretrained import CONFIG_NAME, WEIGHTS_NAME, load_pretrained
from cowvla.models.vla import VLAConfig, VLADecoder
from cowvla.models.vq import VisualTokenizer, VQConfig
from cowvla.tokenizers.vocab import VocabLayout


def _smoke_models() -> dict:
    model = compose(["preset=smoke"]).model
    wan = compose(["preset=smoke", "ablation=wan_latent"]).model.wan  # 1+4k frames
    plain = lambda node: {k: v for k, v in dict(node).items()}  # noqa: E731
    layout = VocabLayout(text_size=20, visual_size=model.vq.codebook_size, action_size=30, latent_action_size=8)
    return {
        "vq": lambda: VisualTokenizer(VQConfig(**plain(model.vq))),
        "vidtwin": lambda: LatentMotionExtractor(LMEConfig(**plain(model.vidtwin))),
        "wan": lambda: WanVAE(WanConfig(**plain(wan))),
        "lapa": lambda: LAPA(LAPAConfig(**plain(model.lapa))),
        "villa_x": lambda: VillaX(VillaXConfig(**plain(model.villa_x))),
        "vla": lambda: VLADecoder(VLAConfig(**{**plain(model.vla), "latent_dim": 6, "image_tokens": 16}), layout),
    }


FAMILIES = _smoke_models()


@pytest.mark.parametrize("family", list(FAMILIES))
def test_save_pretrained_round_trips_class_config_and_weights(family, tmp_path):
    torch.manual_seed(0)
    model = FAMILIES[family]()
    model.save_pretrained(tmp_path / family)
    assert {p.name for p in (tmp_path / family).iterdir()} == {CONFIG_NAME, WEIGHTS_NAME}
    loaded = type(model).from_pretrained(tmp_path / family)
    assert loaded.config == model.config and not loaded.training
    again = load_pretrained(tmp_path / family)
    assert type(again) is type(model)
    state, reloaded = model.state_dict(), again.state_dict()
    assert state.keys() == reloaded.keys()
    assert all(torch.equal(state[k], reloaded[k]) for k in state)


def test_from_pretrained_refuses_another_family(tmp_path):
    FAMILIES["lapa"]().save_pretrained(tmp_path)
    with pytest.raises(ValueError, match="holds a LAPA, not a VillaX"):
        VillaX.from_pretrained(tmp_path)


def _edit_saved_config(folder: Path, fields: dict) -> None:
    path = folder / CONFIG_NAME
    saved = json.loads(path.read_text())
    saved["config"].update(fields)
    path.write_text(json.dumps(saved))


# Fields that folders saved by earlier versions hold, at the values they hold there.
RETIRED_AS_SAVED = {"lapa": {"frame_gap": 0.6}, "vla": {"visual_keypoints": 4, "visual_film": False},
                    "vidtwin": {"motion_source": "latent"}}


@pytest.mark.parametrize("family", list(RETIRED_AS_SAVED))
def test_a_folder_saved_before_a_field_was_retired_still_loads(family, tmp_path):
    torch.manual_seed(0)
    model = FAMILIES[family]()
    model.save_pretrained(tmp_path)
    _edit_saved_config(tmp_path, RETIRED_AS_SAVED[family])
    loaded = load_pretrained(tmp_path)
    assert loaded.config == model.config
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), loaded.state_dict().values()))


@pytest.mark.parametrize("family, setting", [("vla", {"visual_film": True}), ("vidtwin", {"motion_source": "delta"})])
def test_a_folder_saved_with_a_setting_that_is_gone_is_refused_by_name(family, setting, tmp_path):
    FAMILIES[family]().save_pretrained(tmp_path)
    _edit_saved_config(tmp_path, setting)
    (name, value), = setting.items()
    with pytest.raises(ValueError, match=re.escape(f"{tmp_path}: saved with {name}={value!r}, a setting this version")):
        load_pretrained(tmp_path)
