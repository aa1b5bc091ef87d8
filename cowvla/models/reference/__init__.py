"""Reference policies of the learnability ladder: behaviour cloning of action chunks from the
privileged state (`StateBC`) and from pixels (`PixelBC`), both conditioned on the instruction.

They are the rungs below the VLA decoder: trained on the same demos and executed like it
(l_a-step chunks, open loop), they say what this data and compute allow with perfect
perception and with a small convolutional one, so the decoder's gap to them is measurable.
"""

from cowvla.models.reference.config import PixelBCConfig, StateBCConfig
from cowvla.models.reference.pixel_bc import PixelBC
from cowvla.models.reference.state_bc import StateBC

__all__ = ["PixelBC", "PixelBCConfig", "StateBC", "StateBCConfig"]
