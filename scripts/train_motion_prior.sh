#!/usr/bin/env sh
# Train the fit's motion model shipped in src/mocon/kinematic/data/motion_prior.pt: the DeepMimic clips of
# the pybullet wheel except walk, run and jump (held out for the fit's tests and
# experiments/fit_synthetic.py) and the real captures of scripts/fetch_real_motion.py except CMU subject 01
# (assimp_01_01, assimp_01_03: held apart for bench/fit_real.py), i.e. Boxing_Toes and the 5 holosoma
# climbing captures. Fetches the captures once into $DATA (skipped when $DATA/sources.json exists).
# The settings are those measured best by bench/fit_real.py (mocon.kinematic.motion_prior's docstring,
# config/fit.yaml's latent_prior_scale). ~4 min on one core; the result is the shipped file bit for bit.
set -eu
PY=${PY:-.venv/bin/python}
MOCON=${MOCON:-.venv/bin/mocon}
DATA=${DATA:-out/real_motion}
OUT=${OUT:-src/mocon/kinematic/data/motion_prior.pt}
CLIPS="backflip cartwheel crawl dance_a dance_b getup_facedown getup_faceup kick punch roll spin spinkick"
[ -f "$DATA/sources.json" ] || "$PY" scripts/fetch_real_motion.py -o "$DATA"
REAL="$DATA/assimp_Boxing_Toes.npz $(ls "$DATA"/holosoma_mocap_climb_seq_*.npz | tr '\n' ' ')"
# shellcheck disable=SC2086  # word splitting of the source lists is intended
$MOCON motion-prior-train $CLIPS $REAL -o "$OUT" --epochs 150 --seed 0 --threads 1 --quiet
