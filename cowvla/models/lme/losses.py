"""Training objective of the LME and of the Wan baseline (paper §3.2 and appendix Training Details).

L_vae = L_rec + λ_p L_p + λ_GAN · w_adapt · L_GAN + λ_KL L_KL, after VidTok's
``GeneralLPIPSWithDiscriminator`` (which VidTwin trains with), except that

- L_rec is reduced by the mean over *all* elements, as the paper's appendix states (VidTok sums
  over elements and averages over the batch), and VidTok's learned output log-variance is left
  out; the reconstruction term is plain L1 (or L2);
- the perceptual term is averaged over frames and added to L_rec rather than per pixel.

A trainer with two optimizers drives it::

    out = model(clip)
    loss, metrics = criterion.generator_loss(clip, out, step, model.last_layer())
    ...step the autoencoder optimizer...
    if criterion.discriminator is not None:
        d_loss, d_metrics = criterion.discriminator_loss(clip, out, step)
        ...step the discriminator optimizer (over criterion.discriminator.parameters())...

``criterion.gan_active(step)`` tells whether the adversarial terms count yet; before
``disc_start`` the discriminator loss is multiplied by zero (as in VidTok), so a trainer may skip
that step to save compute.
"""

from __future__ import annotations

from typing import Protocol

import torch
import torch.nn.functional as F
from torch import nn

from cowvla.models.lme.config import VAELossConfig
from cowvla.models.lme.lpips import LPIPS


class VAEOutput(Protocol):
    """What the loss reads from a model output (``LMEOutput``, ``WanOutput``)."""

    recon: torch.Tensor  # (B, C, T, H, W)
    kl: torch.Tensor  # (B,)


def _frames(clip: torch.Tensor) -> torch.Tensor:
    """(B, C, T, H, W) -> (B·T, C, H, W)."""
    B, C, T, H, W = clip.shape
    return clip.transpose(1, 2).reshape(B * T, C, H, W)


def motion_map(clip: torch.Tensor) -> torch.Tensor:
    """(B, C, T, H, W) -> (B, 1, T, H, W): each pixel's distance from its clip's temporal mean,
    averaged over channels and scaled to mean 1 per clip (a still clip gives zeros)."""
    dev = (clip - clip.mean(dim=2, keepdim=True)).abs().mean(dim=1, keepdim=True)
    return dev / dev.mean(dim=(2, 3, 4), keepdim=True).clamp_min(1e-8)


class PatchDiscriminator(nn.Module):
    """PatchGAN (pix2pix; taming's ``NLayerDiscriminator``), applied to every frame of a clip.

    Its fixed definition: 4×4 convs, LeakyReLU(0.2), BatchNorm, width doubling up to 8× the
    first layer's, N(0, 0.02) conv init and N(1, 0.02) BatchNorm scale init.

    Parameters:
        in_channels: image channels.
        channels: width of the first layer.
        layers: number of stride-2 layers.
    """

    def __init__(self, in_channels: int, channels: int, layers: int):
        super().__init__()
        seq: list[nn.Module] = [nn.Conv2d(in_channels, channels, 4, 2, 1), nn.LeakyReLU(0.2)]
        mult = 1
        for n in range(1, layers + 1):
            prev, mult = mult, min(2**n, 8)
            stride = 2 if n < layers else 1
            seq += [nn.Conv2d(channels * prev, channels * mult, 4, stride, 1, bias=False),
                    nn.BatchNorm2d(channels * mult), nn.LeakyReLU(0.2)]
        seq.append(nn.Conv2d(channels * mult, 1, 4, 1, 1))
        self.net = nn.Sequential(*seq)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.normal_(m.weight, 0.0, 0.02)
            elif isinstance(m, nn.BatchNorm2d):
                nn.init.normal_(m.weight, 1.0, 0.02)
                nn.init.zeros_(m.bias)

    def forward(self, clip: torch.Tensor) -> torch.Tensor:
        """``clip`` (B, C, T, H, W) -> patch logits (B·T, 1, h', w')."""
        return self.net(_frames(clip))


def hinge_d_loss(logits_real: torch.Tensor, logits_fake: torch.Tensor) -> torch.Tensor:
    return 0.5 * (F.relu(1.0 - logits_real).mean() + F.relu(1.0 + logits_fake).mean())


def adaptive_weight(nll: torch.Tensor, g_loss: torch.Tensor, last_layer: torch.Tensor, max_weight: float,
                    eps: float) -> torch.Tensor:
    """‖∇_w L_nll‖ / (‖∇_w L_g‖ + eps) at the decoder's last layer w, clamped to [0, max_weight] (VQGAN)."""
    nll_grad = torch.autograd.grad(nll, last_layer, retain_graph=True)[0]
    g_grad = torch.autograd.grad(g_loss, last_layer, retain_graph=True)[0]
    return (nll_grad.norm() / (g_grad.norm() + eps)).clamp(0.0, max_weight).detach()


class VAELoss(nn.Module):
    """Generator and discriminator losses of a video VAE.

    Parameters:
        config: a :class:`VAELossConfig`; ``perceptual_weight > 0`` loads LPIPS from its local
            paths, ``gan_weight > 0`` builds ``self.discriminator`` (else it is ``None``).
        in_channels: image channels seen by the discriminator.
    """

    def __init__(self, config: VAELossConfig, in_channels: int = 3):
        super().__init__()
        self.config = config
        self.perceptual = (LPIPS.from_pretrained(config.lpips_vgg_path, config.lpips_lin_path)
                           if config.perceptual_weight > 0 else None)
        self.discriminator = (PatchDiscriminator(in_channels, config.disc_channels, config.disc_layers)
                              if config.gan_weight > 0 else None)

    def gan_active(self, step: int) -> bool:
        return self.discriminator is not None and step >= self.config.disc_start

    def generator_loss(self, clip: torch.Tensor, out: VAEOutput, step: int,
                       last_layer: torch.Tensor) -> tuple[torch.Tensor, dict[str, float]]:
        """Autoencoder loss of ``out`` against ``clip`` (B, C, T, H, W) at training ``step``.

        Without autograd (validation) the adaptive GAN weight cannot be computed and is 0.
        """
        c = self.config
        diff = out.recon - clip
        err = diff.abs() if c.rec_loss == "l1" else diff.pow(2)
        if c.motion_weight > 0:
            weight = 1 + c.motion_weight * motion_map(clip)
            rec = (weight * err).mean() / weight.mean()
        else:
            rec = err.mean()
        nll = rec
        p_loss = torch.zeros((), device=clip.device)
        if self.perceptual is not None:
            p_loss = self.perceptual(_frames(clip), _frames(out.recon)).mean()
            nll = nll + c.perceptual_weight * p_loss
        kl = out.kl.mean()
        loss = nll + c.kl_weight * kl
        g_loss = torch.zeros((), device=clip.device)
        d_weight = torch.zeros((), device=clip.device)
        if self.gan_active(step):
            g_loss = -self.discriminator(out.recon).mean()
            if torch.is_grad_enabled():
                d_weight = c.gan_weight * adaptive_weight(nll, g_loss, last_layer, c.adaptive_weight_max,
                                                          c.adaptive_weight_eps)
            loss = loss + d_weight * g_loss
        metrics = {"loss": loss.item(), "rec_loss": rec.item(), "p_loss": p_loss.item(), "kl_loss": kl.item(),
                   "g_loss": g_loss.item(), "d_weight": d_weight.item()}
        return loss, metrics

    def discriminator_loss(self, clip: torch.Tensor, out: VAEOutput,
                           step: int) -> tuple[torch.Tensor, dict[str, float]]:
        """Hinge loss of the PatchGAN on real ``clip`` vs detached ``out.recon``; × 0 before ``disc_start``."""
        if self.discriminator is None:
            raise RuntimeError("discriminator_loss needs gan_weight > 0 (no discriminator was built)")
        logits_real = self.discriminator(clip.detach())
        logits_fake = self.discriminator(out.recon.detach())
        factor = 1.0 if self.gan_active(step) else 0.0
        loss = factor * hinge_d_loss(logits_real, logits_fake)
        metrics = {"disc_loss": loss.item(), "logits_real": logits_real.mean().item(),
                   "logits_fake": logits_fake.mean().item(), "disc_factor": factor}
        return loss, metrics
