"""``mocon demo``: the embedded default job, a real mocap clip captured end to end from a virtual video.

A DeepMimic clip (real motion capture shipped in the ``pybullet`` wheel) is the ground truth. It is set
on the ground, posed with FreeBody and seen by a virtual camera (:func:`mocon.kinematic.synthetic.observe`:
COCO-17 keypoints with pixel noise and random drop-outs), which gives ``observation/keypoints.json``
and ``observation/camera.json``, the same files a user brings. These are captured by
:func:`mocon.pipeline.capture.capture` (fit, character, tracking with the default sampler, exports, video,
report) and the report compares the kinematic reference and the physical result with the ground truth.
"""

from __future__ import annotations

from pathlib import Path

from mocon.body import load_body_model
from mocon.formats.deepmimic import load_deepmimic
from mocon.formats.keypoints import write_kp_json
from mocon.kinematic.synthetic import observe, place_on_ground
from mocon.pipeline.capture import CaptureOptions, CaptureResult, capture


def demo(out_dir: str | Path, clip: str = "walk", opts: CaptureOptions | None = None,
         noise_px: float = 2.0, dropout: float = 0.05, seed: int = 0) -> CaptureResult:  # fmt: skip
    """Observe ``clip`` through a virtual camera and capture it into ``out_dir`` (resumable)."""
    out = Path(out_dir)
    body = load_body_model("free")
    truth = place_on_ground(load_deepmimic(clip, fps=30.0, body=body), body)
    obs = observe(truth, body, noise_px=noise_px, dropout=dropout, seed=seed)
    kp_path, cam_path = out / "observation" / "keypoints.json", out / "observation" / "camera.json"
    if not kp_path.is_file():
        write_kp_json(kp_path, obs.track())
        obs.camera.save(cam_path)
    truth.save(out / "ground_truth.npz")
    opts = opts or CaptureOptions()
    opts.camera = cam_path
    return capture(kp_path, out, opts, ground_truth=truth)
