"""Training of the distribution prior (paper, "Distribution prior training", Eqs. 5-9).

Stage ``kl`` (pre-training): the encoder alone, ``L_kl = KL(Q(dq | s_{t-1}, q~_t) || D(mu_t, sigma_t))``
(Eq. 5, the encoder's diagonal Gaussian against the CMA-ES pseudo ground truth, averaged over the free
coordinates).

Stage ``two-branch``: starts from the ``kl`` weights of the same directory. Per batch a correction is
drawn from the encoder by reparameterisation, ``dq = mu + sigma * eps``, the target ``q_bar = base_t + dq``
(the tracker's base target of the pair, :mod:`mocon.prior.dataset`) is simulated for one frame from
``s_{t-1}`` by the real simulator (the non-differentiable physical branch, one batched MuJoCo rollout),
and the pose decoder (target, state) -> (pose, joints) is trained
to imitate it while its output is pulled to the reference:

    L_sim = ||q^_t - q_t||^2 + w_j ||j^_t - j_t||^2       (Eq. 6, q, j simulated)
    L_rec = ||q^_t - q~_t||^2 + w_j ||j^_t - j~_t||^2     (Eq. 7, q~, j~ the reference)
    L_dist = L_sim + L_rec + lambda L_kl + L_reg         (Eq. 9, lambda = 0.2)

``L_reg = lambda_reg ||phi||^2`` (Eq. 8, the sum of squares of every trained parameter) is added to
the loss of both stages (AdamW's own decoupled decay is ``weight_decay``, 0 by default).
L_rec reaches the encoder through the sampled target: the encoder learns to propose targets whose
(decoded) simulation lands on the reference.
Rollouts that blew up are left out of L_sim. Joints are in the heading frame of ``s_{t-1}``. For the
first ``decoder_warmup_epochs`` epochs only the decoder learns, from L_sim (encoder frozen): until the
decoder imitates the simulator, L_rec's gradient through it would steer the encoder at random.

Reproducibility: the model is initialised from the seed; batches (numpy generator) and the
reparameterisation noise (torch generator) have their own generators whose states, with the model,
optimiser, epoch and log, are saved in ``checkpoint_<stage>.pt`` after every epoch; ``resume``
continues from it and reproduces the uninterrupted run's curve exactly (same process settings).
Outputs in the weights directory: ``prior_<stage>.pt`` (weights + normalisation, what the sampler
loads; also copied to ``prior.pt``), ``log_<stage>.csv``, ``checkpoint_<stage>.pt``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mocon import config
from mocon.control.samplers import correction_bounds
from mocon.errors import MoconError
from mocon.fileio import atomic_path
from mocon.prior.dataset import load_dataset, make_dynamics
from mocon.prior.features import canonical_joints, canonical_state, encoder_input, heading_frame
from mocon.prior.networks import Prior, kl_diag
from mocon.sim.state import Q_DIM

STAGES = ("kl", "two-branch")
LOG_COLUMNS = ("epoch", "loss", "kl", "sim", "rec", "reg", "val_kl", "invalid")


def prepare(data: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Network inputs and targets (float32) of the dataset's pairs."""
    state = data["state"]
    origin, rot = heading_frame(state)
    return {
        "x": encoder_input(state, data["ref_state"][:, :Q_DIM]).astype(np.float32),
        "cs": canonical_state(state, origin, rot).astype(np.float32),
        "mu": data["mu"].astype(np.float32),
        "std": data["std"].astype(np.float32),
        "ref_pose": data["ref_state"][:, 6:Q_DIM].astype(np.float32),
        "base": data["base"].astype(np.float32),
        "ref_joints": canonical_joints(data["ref_joints"], origin, rot).astype(np.float32),
        "state": state,
        "origin": origin,
        "rot": rot,
    }


def _split(n: int, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    perm = np.random.default_rng([seed, 7]).permutation(n)
    n_val = int(round(fraction * n)) if n >= 10 else 0
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def _write_log(path: Path, rows: list[dict[str, float]]) -> None:
    lines = [",".join(LOG_COLUMNS)]
    for r in rows:
        lines.append(",".join(str(int(r[c])) if c == "epoch" else f"{float(r[c]):.8g}" for c in LOG_COLUMNS))
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")


def dataset_lead(data_dir: str | os.PathLike[str]) -> float:
    """The ``target_lead`` (s) of a dataset's base targets, from its ``meta.json``."""
    import json

    meta = Path(data_dir) / "meta.json"
    try:
        return float(json.loads(meta.read_text())["settings"]["target_lead"])
    except (OSError, ValueError, KeyError) as exc:
        msg = f"{meta}: no dataset settings with 'target_lead' ({exc}); regenerate the data"
        raise MoconError(msg) from None


def read_log(path: str | os.PathLike[str]) -> list[dict[str, float]]:
    lines = Path(path).read_text().strip().splitlines()
    head = lines[0].split(",")
    return [dict(zip(head, map(float, ln.split(",")), strict=True)) for ln in lines[1:]]


def train(
    data_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    stage: str = "kl",
    epochs: int | None = None,
    resume: bool = False,
    seed: int | None = None,
    settings: dict[str, Any] | None = None,
    progress: bool = True,
    data: dict[str, np.ndarray] | None = None,
) -> dict[str, Any]:
    """Train one stage up to ``epochs`` epochs in all (resuming from its checkpoint with ``resume``)."""
    if stage not in STAGES:
        raise MoconError(f"unknown stage {stage!r}; choose one of {', '.join(STAGES)}")
    pc = config.load("prior")
    tc = dict(pc["train"]) if settings is None else {**pc["train"], **settings}
    net_cfg = dict(pc["network"])
    seed = int(tc["seed"] if seed is None else seed)
    epochs = int(tc["epochs"][stage] if epochs is None else epochs)
    if epochs < 1:
        raise MoconError(f"--epochs must be >= 1, got {epochs}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / f"checkpoint_{stage}.pt"
    log_path = out / f"log_{stage}.csv"
    weights_path = out / f"prior_{stage}.pt"

    d = prepare(load_dataset(data_dir) if data is None else data)
    n = d["x"].shape[0]
    tr, va = _split(n, float(tc["val_fraction"]), seed)
    lo, hi = correction_bounds()
    free = hi > lo

    torch.manual_seed(seed)
    if stage == "two-branch":
        init = out / "prior_kl.pt"
        if not init.is_file():
            raise MoconError(f"{init}: missing; run the kl stage into {out} first")
        model = Prior.load(init)
    else:
        model = Prior(net_cfg, free)
        model.encoder.norm.fit(d["x"][tr])
        model.decoder.norm.fit(d["cs"][tr])
        with torch.no_grad():  # decoder joints start at the mean reference joints (heading frame)
            model.decoder.net[-1].bias[-72:] = torch.as_tensor(d["ref_joints"][tr].mean(0).reshape(-1))
    params = list(model.encoder.parameters() if stage == "kl" else model.parameters())
    opt = torch.optim.AdamW(params, lr=float(tc["lr"]), weight_decay=float(tc["weight_decay"]))
    np_rng = np.random.default_rng([seed, 11, STAGES.index(stage)])
    gen = torch.Generator().manual_seed(seed * 1000 + 17)
    rows: list[dict[str, float]] = []
    start = 0
    if resume and ckpt_path.is_file():
        ck = torch.load(ckpt_path, map_location="cpu", weights_only=False)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        np_rng.bit_generator.state = ck["np_rng"]
        gen.set_state(ck["torch_gen"])
        rows = list(ck["rows"])
        start = int(ck["epoch"])
    elif resume:
        raise MoconError(f"{ckpt_path}: no checkpoint to resume from")

    t = {k: torch.as_tensor(d[k]) for k in ("x", "cs", "mu", "std", "ref_pose", "base", "ref_joints")}
    mask = torch.as_tensor(free)
    bs = int(tc["batch_size"])
    lam, lsim, lrec, wj = (float(tc[k]) for k in ("lambda_kl", "lambda_sim", "lambda_rec", "joint_weight"))
    lreg = float(tc["lambda_reg"])
    decoder_params = list(model.decoder.parameters())
    lead = dataset_lead(data_dir) if data is None else float(tc.get("target_lead", 0.0))
    warmup = int(tc.get("decoder_warmup_epochs", 0))
    dyn = make_dynamics(int(tc["nthread"])) if stage == "two-branch" else None
    from tqdm import tqdm

    bar = tqdm(range(start, epochs), desc=f"prior-train {stage}", unit="epoch", disable=not progress)
    try:
        for epoch in bar:
            model.train()
            order = np_rng.permutation(tr)
            sums = {"loss": 0.0, "kl": 0.0, "sim": 0.0, "rec": 0.0, "reg": 0.0, "invalid": 0.0}
            nb = 0
            for b0 in range(0, len(order), bs):
                idx = order[b0 : b0 + bs]
                if len(idx) < 2:  # BatchNorm needs two samples
                    continue
                mu, log_s = model.encoder(t["x"][idx])
                kl = kl_diag(mu, log_s, t["mu"][idx], t["std"][idx], mask).mean()
                if stage == "kl":
                    loss = kl
                    parts = {"kl": kl.item()}
                else:
                    warm = epoch < warmup  # decoder alone learns to imitate the simulator first
                    if warm:
                        mu, log_s = mu.detach(), log_s.detach()
                    eps = torch.randn(mu.shape, generator=gen)
                    dq = mu + torch.exp(log_s) * eps
                    target = t["base"][idx] + dq
                    roll = dyn.rollout(d["state"][idx], target.detach().double().numpy()[:, None])
                    ok = torch.as_tensor(~roll.invalid)
                    q_sim = torch.as_tensor(roll.states[:, 6:Q_DIM], dtype=torch.float32)
                    j_sim = torch.as_tensor(
                        canonical_joints(roll.features.joints, d["origin"][idx], d["rot"][idx]),
                        dtype=torch.float32,
                    )
                    pose, joints = model.decoder(target, t["cs"][idx])
                    per_sim = ((pose - q_sim) ** 2).sum(1) + wj * ((joints - j_sim) ** 2).sum((1, 2))
                    l_sim = (per_sim * ok).sum() / ok.sum().clamp(min=1)
                    per_rec = ((pose - t["ref_pose"][idx]) ** 2).sum(1) + wj * (
                        (joints - t["ref_joints"][idx]) ** 2
                    ).sum((1, 2))
                    l_rec = per_rec.mean()
                    loss = lsim * l_sim if warm else lsim * l_sim + lrec * l_rec + lam * kl
                    parts = {"kl": kl.item(), "sim": l_sim.item(), "rec": l_rec.item(),
                             "invalid": float((~ok).float().mean())}  # fmt: skip
                # L_reg over the weights this step trains: during the warm-up the encoder gets no task
                # gradient, and Adam would turn a lone decay gradient into full lr-sized steps
                frozen = stage != "kl" and epoch < warmup
                reg = lreg * sum((p**2).sum() for p in (decoder_params if frozen else params))
                loss = loss + reg
                parts["reg"] = float(reg.item())
                opt.zero_grad()
                loss.backward()
                opt.step()
                sums["loss"] += loss.item()
                for k, v in parts.items():
                    sums[k] += v
                nb += 1
            row = {k: v / max(nb, 1) for k, v in sums.items()}
            row["epoch"] = epoch + 1
            row["val_kl"] = _val_kl(model, t, va, mask)
            rows.append(row)
            bar.set_postfix(loss=f"{row['loss']:.4g}", val_kl=f"{row['val_kl']:.4g}")
            model.eval()
            extra = {"stage": stage, "epoch": epoch + 1, "data": str(data_dir), "pairs": int(n),
                     "target_lead": lead}  # fmt: skip
            model.save(weights_path, extra)
            _write_log(log_path, rows)
            blob = {
                "model": model.state_dict(),
                "optimizer": opt.state_dict(),
                "np_rng": np_rng.bit_generator.state,
                "torch_gen": gen.get_state(),
                "rows": rows,
                "epoch": epoch + 1,
            }
            with atomic_path(ckpt_path) as tmp:
                torch.save(blob, tmp)
    finally:
        bar.close()
        if dyn is not None:
            dyn.close()
    shutil.copyfile(weights_path, out / "prior.pt")
    return {"weights": str(weights_path), "epochs": epochs, "rows": rows,
            "last": {k: round(v, 5) for k, v in rows[-1].items()} if rows else {}}  # fmt: skip


def _val_kl(model: Prior, t: dict[str, torch.Tensor], va: np.ndarray, mask: torch.Tensor) -> float:
    if len(va) == 0:
        return float("nan")
    model.eval()
    with torch.no_grad():
        mu, log_s = model.encoder(t["x"][va])
        return float(kl_diag(mu, log_s, t["mu"][va], t["std"][va], mask).mean())
