"""Reference motion from 2D keypoints: camera, 4-stage fit, SDF interaction term, synthetic views."""
