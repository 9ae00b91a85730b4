# The neural distribution prior (Neural MoCon, "Distribution prior training", supplement "Training
# details", "CMA-ES"). Loaded by mocon.prior.

# Dataset: pairs (character state at t-1, reference pose at t) from mocap clips at the sampling rate,
# the state by linear interpolation of the clip plus noise (supplement, "Training details"), and a
# CMA-ES pseudo ground-truth distribution over the 51-D correction for each pair.
dataset:
  fps: 30                  # clips resampled to the sampling rate
  # Start states: "interpolated" (the clip's frame t-1 plus noise, the supplement's recipe) or
  # "tracked" (the tracker's traced path at t-1 plus noise, with the tracker's own reference and base
  # target at t: the states a tracked trajectory visits; mocon.prior.dataset).
  states: interpolated
  # Pseudo ground truth: "cmaes" (the paper's: a CMA-ES run per pair, on the states above) or "beam"
  # (mocon.prior.dataset.beam_pairs: each clip tracked once with the default sampler at `tracking`'s N
  # and K; per frame the K states the tracker kept, each paired with its parent's state, and the
  # target D(mu, sigma) the kept corrections' mean and std: corrections that survived the tracker's
  # lookahead, where CMA-ES gives the best of one frame; no noise, the states are the tracker's own;
  # --pairs does not apply: every kept state of the tracks is a pair).
  # Measured (uniform N=1000, K=20, seed 0; walk run punch dance_a dance_b spin spinkick, 4480 pairs,
  # 6 min; KL stage 60 epochs, 40 s): the kept corrections' std is 0.54 w (w the sampling half widths;
  # uniform's own is 0.577 w), their mean at the noise level of 20 draws (median |mu| 0.10 w). Tracked
  # at the learnt sigma (sampler.sigma_scale 1), N=200, K=20, 2 trials (success, frames, MPJPE / e_S
  # mm): walk 2/2 23.7 / 7.27, run 2/2 47.3 / 13.80, kick 0/2 37 of 47, jump 0/2 30 of 54; uniform at
  # the same N: walk 30.2 / 9.75, run 2/2 49.9 / 15.55, kick 1/2 (38), jump 0/2 (38); a Gaussian about
  # zero at 0.54 w: walk 25.6 / 8.15, run 1/2 67.3, kick 28, jump 34; the CMA-ES pseudo ground truth of
  # tracked states (16384 pairs of 13 clips, states: tracked, cmaes.spread: widths, sigma0 0.25; its
  # std ends at 0.18 w in every coordinate) at scale 1: walk 38.3 mm, run 0/2 (12 of 25), kick 26,
  # jump 37.
  pseudo_gt: cmaes         # `mocon prior-data --pseudo-gt` overrides it; the shipped weights: beam
  tracking:                # "tracked": each clip tracked once with the default sampler
    num_samples: 1000      # N
    num_saved: 20          # K
    seed: 0
    max_frames: 150        # 0: the whole clip (150: 5 s of the 30-s Boxing_Toes capture)
    threads: 2             # simulator threads of the tracking
  shard_size: 16           # pairs per npz shard (one worker job; one batched CMA-ES run)
  noise:                   # std of the Gaussian noise added to the interpolated state at t-1
    root_pos: 0.01         # m, horizontal (vertical: a fifth of it)
    root_rot: 0.03         # rad, per axis-angle component
    joint_rot: 0.05        # rad, per axis-angle component
    root_vel: 0.1          # m/s
    root_ang_vel: 0.2      # rad/s
    joint_vel: 0.5         # rad/s
  cmaes:                   # supplement "CMA-ES": (mu_w, lambda)-CMA-ES, popsize 6, 30 generations
    popsize: 6
    generations: 30
    # Initial step as a fraction of each coordinate's bound width. control.yaml's 0.1 (0.4 rad on a
    # hip) makes the search diverge within a frame on DeepMimic pairs; 0.01 lowers L_sam ~3x.
    sigma0: 0.01
    spread: bounds         # initial std sigma0 * (bound width | control.yaml's sampling widths: "widths")
    max_resampling: 10     # redraws of exploded candidates per generation (paper: 100)
  min_std: 0.01            # rad, floor of the pseudo ground-truth std (CMA's final steps are tiny)

# Networks (supplement: encoder 6 FC, decoder 4 FC, batch normalisation + LeakyReLU).
network:
  encoder_hidden: 192
  encoder_layers: 6        # fully connected layers, the last one gives (mu, log sigma)
  decoder_hidden: 192
  decoder_layers: 4
  leaky_slope: 0.2
  log_sigma_min: -6.0      # clamp of the encoder's log sigma (rad)
  log_sigma_max: 0.0

# Training (paper: AdamW, lr 1e-4, batch 32, lambda_kl 0.2 in the two-branch stage).
train:
  lr: 1.0e-4
  batch_size: 32
  weight_decay: 0.0        # AdamW's decoupled decay (L_reg below is explicit instead)
  lambda_reg: 1.0e-5       # L_reg = lambda_reg ||phi||^2 (Eq. 8), sum of squares of the trained weights
  lambda_kl: 0.2           # weight of L_kl in the two-branch stage (Eq. 9)
  lambda_sim: 1.0
  lambda_rec: 1.0
  joint_weight: 1.0        # weight of the joint-position part of L_sim / L_rec (m^2 vs rad^2)
  seed: 0
  val_fraction: 0.1        # pairs held out of the gradient steps, for the logged validation KL
  epochs: {kl: 60, two-branch: 40}
  decoder_warmup_epochs: 10  # two-branch: first epochs train the decoder alone on L_sim (not in paper)
  nthread: 1               # simulator threads in the physical branch

# Use as a sampler of the tracker.
sampler:
  # Multiplies the encoder's sigma when drawing corrections: the learnt sigma (issue 14: at most 2).
  # The shipped weights (beam pseudo ground truth, scripts/train_default_prior.sh), KL-only prior,
  # K=20, 2 trials (bench/prior_efficiency.py --budgets 200 1000 --samplers kl uniform --sigma-scale 1;
  # success, MPJPE mm or frames reached): walk 2/2 22.2 / 18.7 at N=200 / 1000 against uniform's 30.2 /
  # 20.3; run 2/2 49.5 / 53.6 against 49.9 / 50.1; the held-apart kick 0/2 (27 / 31 of 47 frames)
  # against 1/2 (38) / 0/2 (28); the held-apart jump 0/2 (44 / 34 of 54) against 0/2 (38 / 32). (The
  # earlier weights, CMA-ES pseudo ground truth of one frame, needed 20: at 4 they fell at frame ~20.)
  sigma_scale: 1.0
  # For a reference fitted to 2D keypoints (mocon capture, make demo), as control.yaml's fitted uniform
  # box is half the clean one: make demo, `mocon demo --trials 1 --seed S --sampler prior --prior
  # prior_kl.pt`, S = 0-7, means (MPJPE / PA-MPJPE / e_S / e_fz mm against the truth, foot skating; 8 of
  # 8 tracked): scale 1 49.39 / 41.13 / 6.53 / 20.99, 0.88; 0.5 49.87 / 40.45 / 6.53 / 16.78, 0.76;
  # uniform at its fitted settings 49.35 / 40.24 / 6.87 / 23.28, 0.87; the fit 50.64 / 41.44 / 8.48 /
  # 25.49, 1.00.
  fitted_sigma_scale: 0.5
  # Share of each start state's draws taken from the uniform sampler's box U(-w, w) instead of the
  # encoder's Gaussian (mocon.prior.sampler): a mixture with an exploration share. Not measured on clean
  # clips (0 there). For a fitted reference (make demo's eight seeds as above, fitted_sigma_scale 0.5):
  # 0 49.87 / 40.45 / 6.53 / 16.78, 0.76 (per seed 46.8-55.3); 0.25 49.40 / 40.29 / 6.50 / 16.05, 0.83
  # (47.8-50.8): the spread of the uniform sampler's seeds (46.6-51.6) or less, its MPJPE.
  explore: 0.0
  fitted_explore: 0.25
