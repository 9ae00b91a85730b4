"""Skeleton, body models and keypoint maps."""

from __future__ import annotations

from mocon.body.model import BodyModel, BodyOutput, LinkBoxes
from mocon.errors import MoconError

MODEL_IDS = ("free", "smpl")

__all__ = ["MODEL_IDS", "BodyModel", "BodyOutput", "LinkBoxes", "load_body_model"]


def load_body_model(
    model_id: str = "free", smpl_path: str | None = None, gender: str = "neutral"
) -> BodyModel:
    """The body model ``model_id``: ``"free"`` (embedded FreeBody, no files needed) or ``"smpl"``
    (SMPLBody; ``smpl_path`` is an SMPL ``.pkl``/``.npz`` or a folder holding one).

    Raises MoconError for an unknown id, a missing ``smpl_path`` for ``"smpl"``, an ``smpl_path`` given
    with ``"free"``, or a missing/invalid SMPL file (the message names the file).
    """
    mid = str(model_id).strip().lower()
    if mid == "free":
        if smpl_path is not None:
            raise MoconError(f"an SMPL model path ({smpl_path}) was given with body model 'free'; "
                             "use body model 'smpl' to use it")
        from mocon.body.free import FreeBody

        return FreeBody()
    if mid == "smpl":
        if smpl_path is None or str(smpl_path).strip() == "":
            raise MoconError("body model 'smpl' needs the path of the SMPL model files "
                             "(a .pkl/.npz in SMPL layout or a folder holding SMPL_NEUTRAL.pkl)")
        from mocon.body.smpl import SMPLBody

        return SMPLBody(smpl_path, gender=gender)
    raise MoconError(f"unknown body model {model_id!r}; expected one of {', '.join(MODEL_IDS)}")
