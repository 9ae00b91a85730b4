#!/usr/bin/env sh
# Train the default distribution prior shipped in src/mocon/prior/data/prior.pt, for the default character
# (FreeBody, zero shape): the KL stage (Eq. 5) on the beam pseudo ground truth. The two-branch stage
# (Eq. 9, 40 epochs on the same pairs) moved the encoder off its targets (validation KL 0.018 -> 0.63)
# and tracked worse (make demo at sampler.fitted_sigma_scale: 3 of the first 4 seeds fell, MPJPE 74-123
# mm): it is not shipped, and the package ships no separate KL-only file (prior.pt is that prior).
# Pseudo ground truth: the tracker's own beam (prior.yaml dataset.pseudo_gt: beam): each clip tracked once
# with the default sampler at N=1000, K=20 (at most dataset.tracking.max_frames frames), its kept states'
# parents and the kept corrections' per-frame mean and std.
# Training motion: 13 DeepMimic clips of the pybullet wheel and the real capture Boxing_Toes of
# scripts/fetch_real_motion.py (fetched once into $REAL, skipped when $REAL/sources.json exists).
# Held apart: DeepMimic's kick and jump, and the whole CMU source (assimp_01_01, assimp_01_03). The
# holosoma captures step onto boxes, which the flat ground cannot carry: not used.
# ~19 min of tracking with 2 workers (14560 pairs, 5 of the 14 clips tracked to their end), then ~3 min of
# training on 2 cores.
# Resumable: rerun after an interrupt.
set -eu
PY=${PY:-.venv/bin/python}
MOCON=${MOCON:-.venv/bin/mocon}
REAL=${REAL:-out/real_motion}
DATA=${DATA:-out/prior_data}
W=${W:-out/prior_weights}
[ -f "$REAL/sources.json" ] || "$PY" scripts/fetch_real_motion.py -o "$REAL"
TRAIN="$REAL/assimp_Boxing_Toes.npz walk run spin spinkick punch dance_a dance_b backflip cartwheel crawl roll getup_facedown getup_faceup"
# shellcheck disable=SC2086  # word splitting of the clip list is intended
$MOCON prior-data $TRAIN -o "$DATA/beam" --pseudo-gt beam --workers 2
if [ -f "$W/checkpoint_kl.pt" ]; then R=--resume; else R=; fi
$MOCON prior-train "$DATA/beam" -o "$W" --stage kl --epochs 60 $R
mkdir -p src/mocon/prior/data
cp "$W/prior_kl.pt" src/mocon/prior/data/prior.pt
