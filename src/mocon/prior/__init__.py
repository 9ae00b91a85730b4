"""The neural distribution prior: dataset (CMA-ES pseudo ground truth), encoder and pose decoder,
training (KL pre-training, two-branch stage with the simulator), and its use as a tracker sampler."""
