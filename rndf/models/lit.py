"""Lightning training of an NDF on SDF regression."""

from __future__ import annotations

import lightning as L
import torch
import torch.nn.functional as F

from rndf.data.ndf_dataset import MIRROR_SYMMETRIES, canonical_mask
from rndf.models.ndf import NDF, NDFConfig


def sdf_loss(pred_n: torch.Tensor, target_n: torch.Tensor, clip: float) -> torch.Tensor:
    """L1 between truncated SDFs, both in the model's normalised units."""
    return (pred_n.clamp(-clip, clip) - target_n.clamp(-clip, clip)).abs().mean()


def sign_loss(pred_n: torch.Tensor, target_n: torch.Tensor, temperature: float) -> torch.Tensor:
    """Class-balanced BCE on inside/outside with logit -sdf/temperature.

    A thin wall's interior is a few per cent of the queries and its |SDF| is a few millimetres, so
    under L1 alone a wrong sign costs almost nothing and the field drifts to "outside everywhere"
    (validation IoU falls towards 0 while the L1 loss keeps improving). Balancing the two classes
    makes every misclassified interior point cost as much as the whole exterior does on average.
    """
    inside = (target_n < 0).to(pred_n.dtype)
    bce = F.binary_cross_entropy_with_logits(-pred_n / temperature, inside, reduction="none")
    n_in = inside.sum().clamp_min(1.0)
    n_out = (1 - inside).sum().clamp_min(1.0)
    return 0.5 * ((bce * inside).sum() / n_in + (bce * (1 - inside)).sum() / n_out)


def subsample_consistency(ndf: NDF, points: torch.Tensor, latent: torch.Tensor,
                          generator: torch.Generator | None = None) -> torch.Tensor:
    """Relative squared difference between the latent of a cloud and of a random half of it.

    Two subsets of one cloud are the same shape; a latent that differs between them carries
    sampling noise, which the descriptors then inherit.
    """
    n = points.shape[1]
    idx = torch.rand(points.shape[:2], generator=generator).to(points.device).argsort(dim=1)[:, : n // 2]
    half = torch.gather(points, 1, idx[..., None].expand(-1, -1, 3))
    z_half = ndf.encode(half).latent
    num = (latent - z_half).square().sum(dim=(1, 2))
    den = 0.5 * (latent.square().sum(dim=(1, 2)) + z_half.square().sum(dim=(1, 2))).clamp_min(1e-12)
    return (num / den).mean()


def plane_cut(points: torch.Tensor, keep: float, generator: torch.Generator | None = None) -> torch.Tensor:
    """Each cloud cut by a random plane: the `keep` fraction of its points farthest along a random
    direction (B, round(keep * N), 3). A cheap second partial view of the same object, with a
    different mean, spread and visible side, as another camera would give."""
    b, n, _ = points.shape
    k = min(n, max(8, int(round(keep * n))))
    direction = F.normalize(torch.randn(b, 3, generator=generator).to(points), dim=-1)
    along = ((points - points.mean(1, keepdim=True)) * direction[:, None]).sum(-1)
    idx = along.topk(k, dim=1).indices
    return torch.gather(points, 1, idx[..., None].expand(-1, -1, 3))


def descriptor_disagreement(acts_a: list[torch.Tensor], acts_b: list[torch.Tensor]) -> torch.Tensor:
    """How far the same queries' L2-normalised activation descriptors move between two observations,
    relative to how far apart two different queries' descriptors are in the first: the mean over
    queries of |f_a(x) - f_b(x)|^2 over the mean of |f_a(x) - f_a(x')|^2 (x' another query of the
    same cloud). 0: the same descriptors; ~1 or more: a view moves them as much as changing the point.

    Relative, because the absolute distance has a trivial minimum: a common component that swamps
    the normalised descriptor makes all of them alike (measured: the absolute term as a loss shrank
    the spread between queries 10x and the ratio barely moved; docs/ndf.md, "Training").
    """
    fa = F.normalize(torch.cat(acts_a, dim=-1), dim=-1)
    fb = F.normalize(torch.cat(acts_b, dim=-1), dim=-1)
    other = torch.roll(fa, shifts=1, dims=1)   # queries are drawn at random: a neighbour in the list is any other
    spread = (fa - other).square().sum(-1).mean().clamp_min(1e-8)
    return (fa - fb).square().sum(-1).mean() / spread


def frame_loss(pred: torch.Tensor, frame: torch.Tensor, enc, symmetry: str) -> torch.Tensor:
    """Squared error of the predicted up axis, heading axis and box-centre offset (model units).

    The heading is skipped for shapes of revolution (`axial`) and compared up to sign for `box` and
    `box_long` shapes (x and -x are the same container)."""
    up, heading, centre = frame[..., 0], frame[..., 1], frame[..., 2]
    offset = (centre - enc.centre[:, 0]) / enc.unit[:, 0]
    err = (pred[..., 0] - up).square().sum(-1) + (pred[..., 2] - offset).square().sum(-1)
    if symmetry == "none":
        err = err + (pred[..., 1] - heading).square().sum(-1)
    elif symmetry in MIRROR_SYMMETRIES:
        err = err + torch.minimum((pred[..., 1] - heading).square().sum(-1),
                                  (pred[..., 1] + heading).square().sum(-1))
    return err.mean()


class NDFModule(L.LightningModule):
    def __init__(self, model: dict, optim: dict, loss: dict, category: str):
        """`optim`, `loss`: every setting of the two, as `rndf.models.train.train` builds them."""
        super().__init__()
        self.save_hyperparameters()
        self.ndf = NDF(NDFConfig.from_dict(model), category)
        self.optim_cfg, self.loss_cfg = optim, loss

    def _supervised(self, enc, pred_n, acts, batch) -> tuple[torch.Tensor, dict]:
        """The SDF, sign, canonical, frame and part losses of one observation of the batch's objects."""
        sdf = batch[2]
        target_n = sdf / enc.unit[..., 0]
        loss = sdf_loss(pred_n, target_n, self.loss_cfg["clip"])
        weight = float(self.loss_cfg["sign_weight"])
        if weight > 0:
            loss = loss + weight * sign_loss(pred_n, target_n, float(self.loss_cfg["sign_temperature"]))
        terms = {}   # auxiliary errors, logged by the caller
        weight = float(self.loss_cfg["canonical_weight"])
        if weight > 0:
            mask = torch.tensor(canonical_mask(self.loss_cfg["symmetry"]), dtype=pred_n.dtype, device=pred_n.device)
            err = F.smooth_l1_loss(self.ndf.canonical_from(acts), batch[3], beta=0.05, reduction="none")
            terms["canonical_err"] = (err * mask).sum(-1).mean() / mask.sum()
            loss = loss + weight * terms["canonical_err"]
        weight = float(self.loss_cfg["frame_weight"])
        if weight > 0:
            terms["frame_err"] = frame_loss(self.ndf.object_frame(enc), batch[4], enc, self.loss_cfg["symmetry"])
            loss = loss + weight * terms["frame_err"]
        weight = float(self.loss_cfg["part_weight"])
        if weight > 0:
            offset = batch[5] / enc.unit[..., None]                    # (B, M, K, 3) model units
            if self.ndf.cfg.part_offset:
                # the offset head is linear in the query far from a part as near it: no clip
                pred = self.ndf.part_offsets_from(enc, batch[1], acts)
                terms["part_err"] = F.smooth_l1_loss(pred, offset, beta=0.05)
            else:
                # far from a part its exact distance does not matter: clipped (model units)
                target = offset.norm(dim=-1).clamp(max=float(self.loss_cfg["part_clip"]))
                terms["part_err"] = F.smooth_l1_loss(self.ndf.part_from(enc, batch[1], acts), target, beta=0.05)
            loss = loss + weight * terms["part_err"]
        return loss, terms

    def _step(self, batch, cut: bool = False):
        points, query, sdf = batch[:3]
        # the step's random draws from (seed, step), not the global generator: a resumed run repeats them
        g = torch.Generator().manual_seed(int(self.loss_cfg.get("seed", 0)) * 1_000_003 + int(self.global_step))
        enc = self.ndf.encode(points)
        pred_n, acts = self.ndf.decode(enc, query)
        loss, terms = self._supervised(enc, pred_n, acts, batch)
        weight = float(self.loss_cfg["consistency_weight"])
        if weight > 0:
            loss = loss + weight * subsample_consistency(self.ndf, points, enc.latent, g)
        weight = float(self.loss_cfg["view_weight"])
        if weight > 0 and cut:
            # a second, plane-cut view of every cloud: supervised like the first (the two share the
            # loss's weight) and its descriptors of the same queries pulled to the first view's
            lo, hi = self.loss_cfg["view_keep"]
            keep = lo + (hi - lo) * float(torch.rand((), generator=g))
            enc_cut = self.ndf.encode(plane_cut(points, keep, g))
            pred_cut, acts_cut = self.ndf.decode(enc_cut, query)
            loss_cut, _ = self._supervised(enc_cut, pred_cut, acts_cut, batch)
            terms["view_disagreement"] = descriptor_disagreement(acts, acts_cut)
            terms["cut_loss"] = loss_cut
            loss = 0.5 * (loss + loss_cut) + weight * terms["view_disagreement"]
        return loss, pred_n * enc.unit[..., 0], sdf, terms, acts

    def training_step(self, batch, batch_idx):
        loss, _, _, terms, _ = self._step(batch, cut=True)
        self.log("train/loss", loss, prog_bar=True)
        self.log_dict({f"train/{k}": v for k, v in terms.items()})
        return loss

    def validation_step(self, batch, batch_idx):
        loss, pred, sdf, terms, acts = self._step(batch)
        near = sdf.abs() < 0.01
        inside_p, inside_t = pred < 0, sdf < 0
        iou = (inside_p & inside_t).sum() / (inside_p | inside_t).sum().clamp_min(1)
        self.log_dict({f"val/{k}": v for k, v in terms.items()})
        # how much a plane cut (70 % kept, a direction fixed per batch index) moves the descriptors:
        # comparable between runs whatever their training losses
        with torch.no_grad():
            cut = plane_cut(batch[0], 0.7, torch.Generator().manual_seed(batch_idx))
            _, acts_cut = self.ndf.decode(self.ndf.encode(cut), batch[1])
        self.log("val/view_disagreement", descriptor_disagreement(acts, acts_cut))
        self.log_dict({"val/loss": loss, "val/iou": iou,
                       "val/near_abs_err_m": (pred - sdf).abs()[near].mean()}, prog_bar=True)

    def configure_optimizers(self):
        opt = torch.optim.Adam(self.parameters(), lr=self.optim_cfg["lr"])
        steps = int(self.optim_cfg["max_steps"])
        warm = int(self.optim_cfg["warmup_steps"])
        final = float(self.optim_cfg["final_lr_fraction"])

        def schedule(step: int) -> float:
            if step < warm:
                return (step + 1) / warm
            t = min(1.0, (step - warm) / max(1, steps - warm))
            return final + (1 - final) * 0.5 * (1 + torch.cos(torch.tensor(t * torch.pi)).item())

        sched = torch.optim.lr_scheduler.LambdaLR(opt, schedule)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}
