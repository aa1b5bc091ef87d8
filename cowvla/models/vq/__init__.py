"""Visual tokenizer (VQGAN-style ``diffusers.VQModel``): frames ⇄ discrete code ids."""

from cowvla.models.vq.config import VQConfig
from cowvla.models.vq.losses import codebook_usage
from cowvla.models.vq.model import IMAGES, VisualTokenizer, VQOutput

__all__ = ["IMAGES", "VQConfig", "VQOutput", "VisualTokenizer", "codebook_usage"]
