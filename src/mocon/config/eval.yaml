# Thresholds of the plausibility metrics (src/mocon/eval/metrics.py).
# A foot is in contact when its joint is less than this above its standing height (the joint's lowest
# height over the sequence, or the character's sole offset): the SMPL foot joint is 4-5.5 cm above the
# sole on the FreeBody character, so a threshold on the raw height (5 cm before) counted every
# simulated frame as contact and no reference frame (foot skating 1.0 vs 0.0 on the DeepMimic walk).
foot_contact_height: 0.02   # m
foot_sole_offset_max: 0.08  # m: cap of the standing height taken from the sequence (a foot never lower is never down)
foot_slide_speed: 0.1       # m/s: a contact foot moving faster than this horizontally is skating
