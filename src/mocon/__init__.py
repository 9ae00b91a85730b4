"""mocon: physics-based human motion capture from monocular video (Neural MoCon, CVPR 2022)."""

__version__ = "0.1.0"
