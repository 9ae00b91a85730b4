"""Latent motion prior: a sequence VAE over body poses, in the manner of DMMR (Huang et al. 2021).

A pose sequence ``theta_{1:T}`` (the 23 body-joint rotations, SMPL joints 1..23, root excluded) is
encoded, as 6-D rotations (the first two columns of each rotation matrix, 138 numbers per frame), by a
bidirectional GRU into one Gaussian latent per frame, ``q(z_t | theta_{1:T}) = N(mu_t, diag(s_t^2))``
(``latent`` = 32 dimensions), and decoded by a second bidirectional GRU from ``z_{1:T}`` back to 6-D
rotations (Gram-Schmidt to rotation matrices, then axis-angles for the body model). Training loss,
per frame and averaged over the batch:

    L = ||R(dec(z)) - R(theta)||_F^2  (summed over the 23 joints)  +  kl * KL(q(z_t | .) || N(0, I))

with ``z_t = mu_t + s_t eps`` (reparameterisation). The fit then optimises ``z`` (eq. 3 of the paper:
``||z_t||^2`` plus the second difference of ``z``) and decodes it to poses; its initial ``z`` is the
encoding ``mu`` of the initial poses.

Data: AMASS-format npz motions (:meth:`mocon.motion.Motion.load`) or DeepMimic clip names
(:func:`mocon.formats.deepmimic.load_deepmimic`, resampled to 30 fps). Augmentation: mirroring (left
and right joints swapped with :data:`mocon.body.skeleton.JOINT_MIRROR`, each rotation reflected across
the sagittal plane: canonical X is the body's left, so axis-angle ``(a, b, c) -> (a, -b, -c)``) and
time warping (each training window is cut from the clip resampled at a random speed in
``speed_range``, quaternion interpolation per joint).

The shipped weights (``kinematic/data/motion_prior.pt``) were trained on the free DeepMimic clips
except walk, run and jump (held out: the fit tests and ``experiments/fit_synthetic.py`` use them) and
the real captures of ``scripts/fetch_real_motion.py`` except CMU subject 01 (:data:`HELD_OUT_REAL`,
fitted by ``bench/fit_real.py``): Boxing_Toes and the 5 holosoma climbing captures, 5059 frames in all,
by ``scripts/train_motion_prior.sh`` (fetches the captures into ``out/real_motion``, then)

    mocon motion-prior-train backflip cartwheel crawl dance_a dance_b getup_facedown getup_faceup \\
        kick punch roll spin spinkick out/real_motion/assimp_Boxing_Toes.npz \\
        out/real_motion/holosoma_mocap_climb_seq_{0,1,2,3,4}.npz \\
        -o src/mocon/kinematic/data/motion_prior.pt --epochs 150 --seed 0

The :class:`PriorConfig` defaults and the 150 epochs are the ones measured best on
``bench/fit_real.py`` (the held-apart CMU 01_01 capture, 4 azimuths; the fit's mean PA-MPJPE): a wider
latent (64) 84.0 mm against 74.4 (``latent_prior_scale`` 0.1), KL weight 1e-2 79.5 against 73.3 (0.3),
400 epochs 79.7 against 73.3 (0.3), although it reconstructs the capture's own poses better (encoded
and decoded: 54.2 against 59.6 mm); 80-frame training windows (``window``) 74.5 against 73.3 (0.3);
another seed 73.3.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import roma
import torch
from torch import nn
from tqdm.auto import tqdm

from mocon.body.skeleton import JOINT_MIRROR, NUM_JOINTS
from mocon.errors import MoconError
from mocon.fileio import atomic_path

NUM_BODY = NUM_JOINTS - 1  # 23 body joints (root excluded)
DEFAULT_WEIGHTS = Path(__file__).parent / "data" / "motion_prior.pt"
HELD_OUT_CLIPS: tuple[str, ...] = ("walk", "run", "jump")
# Real captures of scripts/fetch_real_motion.py held apart from training (CMU subject 01, both files of
# the session): bench/fit_real.py fits them.
HELD_OUT_REAL: tuple[str, ...] = ("assimp_01_01", "assimp_01_03")
FORMAT = "mocon-motion-prior-1"


# ------------------------------------------------------------------------------------ rotations
def rotvec_to_6d(rv: torch.Tensor) -> torch.Tensor:
    """(..., 23, 3) axis-angles -> (..., 138) 6-D rotations (first two matrix columns)."""
    m = roma.rotvec_to_rotmat(rv)
    return m[..., :, :2].reshape(*rv.shape[:-2], -1)


def sixd_to_rotmat(x: torch.Tensor) -> torch.Tensor:
    """(..., 138) -> (..., 23, 3, 3) rotation matrices (Gram-Schmidt)."""
    return roma.special_gramschmidt(x.reshape(*x.shape[:-1], NUM_BODY, 3, 2))


def mirror_poses(poses: np.ndarray) -> np.ndarray:
    """(T, 24, 3) axis-angles of the mirrored motion (sagittal plane, left/right swapped)."""
    out = np.asarray(poses, dtype=np.float64)[:, list(JOINT_MIRROR)].copy()
    out[..., 1:] *= -1.0
    return out


def time_warp(body: np.ndarray, speed: float) -> np.ndarray:
    """(T, 23, 3) axis-angles resampled at ``speed`` (frames t = 0, speed, 2 speed, ...)."""
    T = body.shape[0]
    if T < 2 or abs(speed - 1.0) < 1e-9:
        return body
    q = roma.rotvec_to_unitquat(torch.as_tensor(body, dtype=torch.float64))  # (T, J, 4)
    # Consecutive quaternions on the same hemisphere, then normalised linear interpolation.
    sign = torch.ones(q.shape[:2], dtype=q.dtype)
    dots = (q[1:] * q[:-1]).sum(-1)
    sign[1:] = torch.cumprod(torch.where(dots < 0, -1.0, 1.0).to(q.dtype), dim=0)
    q = q * sign[..., None]
    t = torch.arange(0.0, T - 1 + 1e-9, speed, dtype=torch.float64)
    i0 = t.floor().long().clamp(max=T - 2)
    w = (t - i0)[:, None, None]
    qi = (1 - w) * q[i0] + w * q[i0 + 1]
    return roma.unitquat_to_rotvec(qi / qi.norm(dim=-1, keepdim=True)).numpy()


# -------------------------------------------------------------------------------------- the model
@dataclass
class PriorConfig:
    latent: int = 32
    hidden: int = 96
    kl: float = 1e-3


class MotionVAE(nn.Module):
    """Bidirectional-GRU encoder and decoder over (B, T, 138) 6-D pose sequences, one latent per frame."""

    def __init__(self, config: PriorConfig | None = None) -> None:
        super().__init__()
        c = self.config = config or PriorConfig()
        d = 6 * NUM_BODY
        self.enc_in = nn.Sequential(nn.Linear(d, c.hidden), nn.LeakyReLU(0.1))
        self.enc_rnn = nn.GRU(c.hidden, c.hidden, batch_first=True, bidirectional=True)
        self.enc_out = nn.Linear(2 * c.hidden, 2 * c.latent)
        self.dec_in = nn.Sequential(nn.Linear(c.latent, c.hidden), nn.LeakyReLU(0.1))
        self.dec_rnn = nn.GRU(c.hidden, c.hidden, batch_first=True, bidirectional=True)
        self.dec_out = nn.Linear(2 * c.hidden, d)
        self.register_buffer("mean6d", torch.zeros(d))

    @property
    def latent_dim(self) -> int:
        return self.config.latent

    def encode(self, x6: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, T, 138) -> mu, logvar, each (B, T, latent)."""
        h, _ = self.enc_rnn(self.enc_in(x6 - self.mean6d))
        mu, logvar = self.enc_out(h).chunk(2, dim=-1)
        return mu, logvar.clamp(-12.0, 6.0)

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """(B, T, latent) -> (B, T, 138) 6-D rotations."""
        h, _ = self.dec_rnn(self.dec_in(z))
        return self.dec_out(h) + self.mean6d

    def forward(self, x6: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        mu, logvar = self.encode(x6)
        z = mu + torch.randn_like(mu) * (0.5 * logvar).exp()
        return self.decode(z), mu, logvar

    # --- pose-level helpers used by the fit (axis-angles in, axis-angles out) ---
    def encode_poses(self, body: torch.Tensor) -> torch.Tensor:
        """(T, 23, 3) axis-angles -> (T, latent) latent means."""
        x6 = rotvec_to_6d(body.to(self.mean6d.dtype))[None]
        return self.encode(x6)[0][0]

    def decode_poses(self, z: torch.Tensor) -> torch.Tensor:
        """(T, latent) -> (T, 23, 3) axis-angles (differentiable)."""
        rm = sixd_to_rotmat(self.decode(z.to(self.mean6d.dtype)[None])[0])
        return roma.rotmat_to_rotvec(rm)


def save_prior(model: MotionVAE, path: str | os.PathLike[str], meta: dict | None = None) -> None:
    """Write the weights (float32) atomically."""
    state = {k: v.detach().float().cpu() for k, v in model.state_dict().items()}
    blob = {"format": FORMAT, "config": asdict(model.config), "state": state, "meta": meta or {}}
    with atomic_path(path) as tmp:
        torch.save(blob, tmp)


def load_prior(path: str | os.PathLike[str] | None = None, dtype: torch.dtype = torch.float64) -> MotionVAE:
    """The motion VAE saved at ``path`` (default: the shipped weights), in eval mode, frozen."""
    p = Path(path) if path is not None else DEFAULT_WEIGHTS
    if not p.is_file():
        raise MoconError(f"{p}: no such motion-prior weights file")
    try:
        blob = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for a bad file
        raise MoconError(f"{p}: not a motion-prior weights file ({exc})") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise MoconError(f"{p}: not a motion-prior weights file (format {FORMAT!r} expected)")
    model = MotionVAE(PriorConfig(**blob["config"]))
    model.load_state_dict(blob["state"])
    model.meta = blob.get("meta", {})  # type: ignore[attr-defined]
    model = model.to(dtype).eval()
    for q in model.parameters():
        q.requires_grad_(False)
    return model


# ----------------------------------------------------------------------------------------- data
def load_training_motions(sources: Iterable[str | os.PathLike[str]], fps: float = 30.0) -> list[np.ndarray]:
    """(T, 23, 3) body axis-angles of every source: a folder of npz motions, an npz file, or a
    DeepMimic clip name. Motions with another frame rate are used as they are (time warping covers it)."""
    from mocon.formats.deepmimic import is_clip, load_deepmimic
    from mocon.motion import Motion

    out: list[np.ndarray] = []
    for src in sources:
        p = Path(src)
        if p.is_dir():
            files = sorted(p.rglob("*.npz"))
            if not files:
                raise MoconError(f"{p}: no .npz motions in the folder")
            out += [Motion.load(f).poses[:, 1:] for f in files]
        elif p.suffix == ".npz":
            out.append(Motion.load(p).poses[:, 1:])
        elif is_clip(str(src)):
            out.append(load_deepmimic(str(src), fps=fps).poses[:, 1:])
        else:
            raise MoconError(f"{src}: not a folder, an .npz motion or a DeepMimic clip name")
    return out


def _windows(
    motions: Sequence[np.ndarray], n: int, length: int, rng: np.random.Generator, speed_range, mirror: bool
) -> torch.Tensor:
    """n random (length, 23, 3) windows, time-warped and (half of them) mirrored."""
    lens = np.array([len(m) for m in motions], dtype=float)
    batch = []
    for _ in range(n):
        m = motions[rng.choice(len(motions), p=lens / lens.sum())]
        speed = float(rng.uniform(*speed_range))
        w = time_warp(m, speed)
        if len(w) < length:  # short clip: pad by repeating the last frame
            w = np.concatenate([w, np.repeat(w[-1:], length - len(w), axis=0)])
        s = int(rng.integers(0, len(w) - length + 1))
        w = w[s : s + length]
        if mirror and rng.random() < 0.5:
            full = np.concatenate([np.zeros((length, 1, 3)), w], axis=1)
            w = mirror_poses(full)[:, 1:]
        batch.append(w)
    return torch.as_tensor(np.stack(batch), dtype=torch.float32)


def reconstruction_error(model: MotionVAE, body: np.ndarray) -> float:
    """Mean geodesic angle (rad) between a (T, 23, 3) motion and its reconstruction from mu."""
    with torch.no_grad():
        x = torch.as_tensor(body, dtype=model.mean6d.dtype)
        rec = model.decode_poses(model.encode_poses(x))
        return float(
            roma.rotmat_geodesic_distance(roma.rotvec_to_rotmat(rec), roma.rotvec_to_rotmat(x)).mean()
        )


def train_prior(
    motions: Sequence[np.ndarray],
    epochs: int = 400,
    seed: int = 0,
    config: PriorConfig | None = None,
    window: int = 40,
    batch: int = 32,
    steps_per_epoch: int = 4,
    lr: float = 2e-3,
    speed_range: tuple[float, float] = (0.7, 1.4),
    mirror: bool = True,
    progress: bool = True,
) -> MotionVAE:
    """Train a :class:`MotionVAE` on (T, 23, 3) body axis-angle motions (Adam, cosine decay)."""
    if not motions:
        raise MoconError("no training motions")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = MotionVAE(config)
    allp = torch.as_tensor(np.concatenate(list(motions)), dtype=torch.float32)
    with torch.no_grad():
        model.mean6d.copy_(rotvec_to_6d(allp).mean(0))
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    total = epochs * steps_per_epoch
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=total, eta_min=lr * 0.05)
    bar = tqdm(total=total, desc="motion prior", unit="step", disable=not progress, leave=False)
    try:
        for step in range(total):
            x = _windows(motions, batch, window, rng, speed_range, mirror)
            target = roma.rotvec_to_rotmat(x)
            rec6, mu, logvar = model(rotvec_to_6d(x))
            rec = ((sixd_to_rotmat(rec6) - target) ** 2).sum((-1, -2, -3)).mean()
            kl = (0.5 * (mu**2 + logvar.exp() - 1.0 - logvar).sum(-1)).mean()
            loss = rec + model.config.kl * kl
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(model.parameters(), 5.0)
            opt.step()
            sched.step()
            bar.update(1)
            if step % 20 == 0:
                bar.set_postfix_str(f"rec={rec.item():.3f} kl={kl.item():.1f}")
    finally:
        bar.close()
    return model.eval()
