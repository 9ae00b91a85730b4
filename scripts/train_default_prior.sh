#!/usr/bin/env sh
# Train the default distribution prior shipped in src/mocon/prior/data/prior.pt: the default character
# (FreeBody, zero shape), DeepMimic clips from the pybullet wheel, kick and jump held apart.
# 16384 pairs: ~12 min of dataset generation and ~15 min of training on 2 cores. Resumable: rerun after an
# interrupt.
set -eu
MOCON=${MOCON:-.venv/bin/mocon}
DATA=${DATA:-out/prior_data}
W=${W:-out/prior_weights}
PAIRS=${PAIRS:-16384}
TRAIN_CLIPS="walk run spin spinkick punch dance_a dance_b backflip cartwheel crawl roll getup_facedown getup_faceup"
$MOCON prior-data $TRAIN_CLIPS -o "$DATA/train$PAIRS" --pairs "$PAIRS" --seed 0
$MOCON prior-data kick jump -o "$DATA/heldout" --pairs 192 --seed 1   # held apart, for evaluation only
if [ -f "$W/checkpoint_kl.pt" ]; then R=--resume; else R=; fi
$MOCON prior-train "$DATA/train$PAIRS" -o "$W" --stage kl --epochs 60 $R
if [ -f "$W/checkpoint_two-branch.pt" ]; then R=--resume; else R=; fi
$MOCON prior-train "$DATA/train$PAIRS" -o "$W" --stage two-branch --epochs 40 $R
mkdir -p src/mocon/prior/data
cp "$W/prior_two-branch.pt" src/mocon/prior/data/prior.pt
cp "$W/prior_kl.pt" src/mocon/prior/data/prior_kl.pt   # the KL-only prior ("w/o two-branch")
