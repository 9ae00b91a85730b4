# Thresholds of the plausibility metrics (src/mocon/eval/metrics.py).
foot_contact_height: 0.05   # m: a foot lower than this above the ground is in contact
foot_slide_speed: 0.1       # m/s: a contact foot moving faster than this horizontally is skating
