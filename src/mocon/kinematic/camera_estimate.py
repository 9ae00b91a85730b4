r"""The camera estimated from the 2D keypoints themselves, for videos that come without a calibration.

Model. The world is Z-up with the ground at ``z = 0``; the camera's centre is ``C = (0, 0, h)``, its
heading is the world's +Y (a gauge: the ground plane fixes nothing about it), and it is pitched down by
``theta`` and rolled by ``phi`` about its optical axis; square pixels, principal point ``(c_x, c_y)`` at
the image centre, focal length ``f``:

    R = [r', d', w],  w = (0, cos theta, -sin theta),  r = (1, 0, 0),  d = w x r,
    r' = cos phi r + sin phi d,  d' = -sin phi r + cos phi d,        pi(X) = K R (X - C) (OpenCV's).

A person on the ground is, per frame ``t``, a vertical stack of *levels* above a ground point
``g_t = (x_t, y_t, 0)``: level ``k`` (ankles, hips, shoulders, head: the mean of its COCO-17 keypoints,
``config/camera_estimate.yaml``) sits at ``g_t + z_k e_z``, ``z_k`` its height above the soles in the
body model's standing pose (the body's proportions give the metric scale). With ``p_tk`` the observed
level pixel, the estimate solves (``scipy.optimize.least_squares``, sparse Jacobian: frame ``t``'s
residuals depend on the four camera parameters and ``g_t`` only)

    min over (log f, theta, phi, log h, g_1..g_T) of
        sum_tk rho(||pi(g_t + z_k e_z) - p_tk|| / sigma_px) + sum_j ((q_j - mu_j) / s_j)^2,

``rho`` soft-L1 (per pixel coordinate; the stack is not exactly vertical: a walk leans and the feet are
apart) and Gaussian priors on ``q = (log f, theta, phi, log h)`` (``f`` around the image-size guess of
:mod:`mocon.kinematic.camera`).

What the keypoints determine. For a level camera ``v_tk - c_y = f (h - z_k) / y_t``: the rows of one
stack fix ``f / y_t`` and ``h`` together with the horizon row ``v_0 = c_y - f tan theta`` only as
``v_0 + (f / y_t) h``, so the height and the horizon separate when the person's distance ``y_t`` varies
(walking towards or away from the camera), else the priors decide. The focal length shows in the
convergence of the verticals: pitched, they meet at the row ``c_y + f / tan theta``, and with the horizon
``(v_vp - c_y)(c_y - v_0) = f^2``; for a level camera the image of any stack is unchanged by scaling
``f`` and every ``g_t`` together, so ``f`` stays at its prior (the image-size guess).

What is kept. The Gauss-Newton posterior covariance of the camera parameters at the solution,
``Sigma = [(J^T J)^-1]_qq`` (``J`` the Jacobian of all residuals, the priors' included, so the ground
points are marginalised; the Schur complement of their block), tells which of them the data determine:
a parameter whose posterior std ``sqrt(Sigma_jj)`` exceeds its bound (config ``max_posterior_std``) is
held at its prior mean and the others are solved again with it held. On a walk across the view at one
distance the std of ``log h`` is 0.15-0.25 (0.03-0.09 when the distance changes), so the height stays
at the prior's 1.4 m and the pitch is the one that puts the feet on the ground from there; ``f`` is
rarely determined better than its prior (std 0.08-0.2 against 0.2) and is then held at the image-size
guess. Left free, such an ``f`` came out 13% low where the guess was right: the metric prior on the
body offsets ``delta_t`` pulls the horizontal scale of the scene, and with it ``f``, down (measured:
-13.5% at ``body_offset_sigma_m`` 0.1, -0.3% at 1.0 for a 1.5 m / 10 deg camera).
:attr:`CameraEstimate.summary` names what was held and why.

The walking speed. A held height is the prior's 1.4 m whatever the camera; where the person walks with
a component towards or away from the camera, the height sets that walk's speed instead (the depth of
a ground point moves ``d^2 / (f h)`` metres per pixel row at distance ``d``: a camera placed too low
stretches the approach). So when the height is held and the frame rate is known, the estimate is
profiled over heights (``config walking_speed.heights``, the other held parameters held, the rest
solved at each) and the height is the one at which the person's speed, the median over windows of
``window_s`` of the speed of a straight-line fit of the ground points, is ``speed_mps``: among the
heights whose chi^2 (the squared level residuals and body offsets, in units of their sigmas) is within
``max_delta_chi2`` of the profile's best (those the keypoints cannot tell apart), and only where
the speed depends on the height (``|d log v / d log h| >= min_sensitivity``; a walk across the view
at one distance has the same speed from any height) and the profile reaches that speed (a person who
stands has no walking speed); else the prior's height. The speed is a prior like the height's, only a
better one for a walking person: on a synthetic street view (6 m, 15 deg down, 20 m away) the walk's
own speed gives back the height within 1% and the pitch within 0.5 deg, where 1.4 m puts the pitch at
2 deg (``tests/test_kinematic_camera_estimate.py``); a walk 30% slower than ``speed_mps`` comes out
with the camera 23-35% lower.

Too few usable frames (:class:`NoCameraEstimate`, naming why) fall back to
:meth:`Camera.default_for_image` with a warning (:func:`camera_from_detections`).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

from mocon import config as mconfig
from mocon.body.model import BodyModel
from mocon.body.skeleton import NUM_KEYPOINTS
from mocon.errors import MoconError, refuse_unknown_fields
from mocon.formats.keypoints import KeypointTrack
from mocon.kinematic.camera import MIN_DEPTH, Camera, fov_focal

# The file the estimated camera is written to, beside the outputs.
ESTIMATED_CAMERA_FILE = "camera_estimated.json"
FIELDS = ("levels", "ground_level_lift_m", "min_confidence", "min_levels", "min_frames", "max_frames",
          "pixel_sigma", "body_offset_sigma_m", "prior", "max_posterior_std", "init_pitch_deg",
          "bounds", "walking_speed")  # fmt: skip
WALK_FIELDS = ("speed_mps", "window_s", "heights", "max_delta_chi2", "min_sensitivity")
PRIOR_FIELDS = ("focal_log_sigma", "pitch_deg", "pitch_sigma_deg", "roll_sigma_deg", "height_m",
                "height_log_sigma")  # fmt: skip
LEVEL_FIELDS = ("name", "keypoints")
BOUND_FIELDS = ("focal_scale", "pitch_deg", "roll_deg", "height_m")
NUM_CAMERA_PARAMS = 4  # log f, pitch, roll, log h
PARAM_NAMES = ("focal", "pitch", "roll", "height")
MAX_STD_FIELDS = ("focal_log", "pitch_deg", "roll_deg", "height_log")  # config max_posterior_std, in order
# What the summary adds to why a held parameter was not determined (module docstring).
HELD_HINT = {"height": ": the person's distance to the camera barely changes",
             "focal": ": the verticals barely converge"}  # fmt: skip
# A ground point this close to the camera's plane (metres ahead) bounds the per-frame positions.
MIN_GROUND_DISTANCE = 0.05


class NoCameraEstimate(MoconError):
    """The keypoints do not allow a camera estimate (the message says why)."""


@dataclass(frozen=True)
class CameraEstimateConfig:
    """Levels, priors and bounds of the estimate; :meth:`default` reads ``config/camera_estimate.yaml``."""

    levels: list[dict[str, Any]]  # name, keypoints (COCO-17 indices); the first on the ground
    ground_level_lift_m: float
    min_confidence: float
    min_levels: int
    min_frames: int
    max_frames: int
    pixel_sigma: float
    body_offset_sigma_m: float
    prior: dict[str, float]
    max_posterior_std: dict[str, float]
    init_pitch_deg: list[float]
    bounds: dict[str, list[float]]
    walking_speed: dict[str, Any]

    @classmethod
    def default(cls, **overrides: Any) -> CameraEstimateConfig:
        data = {**mconfig.load("camera_estimate"), **overrides}
        src = "config camera_estimate"
        refuse_unknown_fields(src, data, FIELDS)
        refuse_unknown_fields(f"{src}: prior", data["prior"], PRIOR_FIELDS)
        refuse_unknown_fields(f"{src}: bounds", data["bounds"], BOUND_FIELDS)
        refuse_unknown_fields(f"{src}: max_posterior_std", data["max_posterior_std"], MAX_STD_FIELDS)
        refuse_unknown_fields(f"{src}: walking_speed", data["walking_speed"], WALK_FIELDS)
        walk = data["walking_speed"]
        grid = walk.get("heights")
        if not (isinstance(grid, list) and len(grid) == 3 and 0 < float(grid[0]) < float(grid[1])
                and int(grid[2]) >= 3):  # fmt: skip
            raise MoconError(
                f"{src}: walking_speed.heights must be [lowest m, highest m, count >= 3], got {grid}"
            )
        if not all(float(walk.get(k, 0.0)) > 0.0 for k in ("speed_mps", "window_s", "max_delta_chi2")):
            raise MoconError(f"{src}: walking_speed needs a positive speed_mps, window_s and max_delta_chi2")
        missing = [k for k in MAX_STD_FIELDS if not float(data["max_posterior_std"].get(k, 0.0)) > 0.0]
        if missing:
            raise MoconError(f"{src}: max_posterior_std needs a positive {', '.join(missing)}")
        for i, level in enumerate(data["levels"]):
            where = f"{src}: levels[{i}]"
            if not isinstance(level, dict):
                raise MoconError(f"{where} must be a mapping with 'name' and 'keypoints'")
            refuse_unknown_fields(where, level, LEVEL_FIELDS)
            idx = level.get("keypoints")
            if not idx or any(not 0 <= int(k) < NUM_KEYPOINTS for k in idx):
                raise MoconError(f"{where}: field 'keypoints' must list COCO-17 keypoints 0..16, got {idx}")
        if len(data["levels"]) < 2 or not 2 <= int(data["min_levels"]) <= len(data["levels"]):
            raise MoconError(f"{src}: 'min_levels' must be between 2 and the number of levels")
        return cls(**{k: data[k] for k in FIELDS})


@dataclass(frozen=True)
class CameraEstimate:
    camera: Camera
    height_m: float
    pitch_deg: float  # + looking down
    roll_deg: float
    focal_px: float
    frames: int  # frames that entered the estimate
    rms_px: float  # root mean square level reprojection error
    # The parameters (PARAM_NAMES) held at their prior means -> their posterior std when held, in the
    # units of max_std (config max_posterior_std), which it exceeded.
    held: dict[str, float]
    max_std: dict[str, float]
    # The walking speed (m/s) that set a held height (module docstring), None where the height is the
    # keypoints' or the prior's.
    height_from_speed: float | None = None

    def summary(self) -> str:
        """One line: what was estimated, what was held at the prior and why."""
        diag = math.hypot(self.camera.width, self.camera.height)
        fov = math.degrees(2.0 * math.atan(0.5 * diag / self.focal_px))
        values = {"height": f"height {self.height_m:.2f} m", "pitch": f"pitch {self.pitch_deg:.1f} deg down",
                  "roll": f"roll {self.roll_deg:.1f} deg",
                  "focal": f"focal {self.focal_px:.0f} px = {fov:.0f} deg diagonal"}  # fmt: skip
        line = f"camera estimated from {self.frames} frames: " + ", ".join(
            v for k, v in values.items() if k not in self.held
        )
        held = dict(self.held)
        if self.height_from_speed is not None and "height" in held:
            std = 100.0 * held.pop("height")
            line += (f"; {values['height']} from the person's walking speed ({self.height_from_speed:.2f} "
                     f"m/s; the keypoints alone leave it open, posterior std {std:.1f}% (log))")  # fmt: skip
        if held:
            reasons = []
            for name, std in held.items():
                key = MAX_STD_FIELDS[PARAM_NAMES.index(name)]
                unit = " deg" if key.endswith("_deg") else "% (log)"
                scale = 1.0 if key.endswith("_deg") else 100.0
                bound = scale * self.max_std[key]
                reasons.append(f"{values[name]} (posterior std {scale * std:.1f}{unit} > {bound:.1f}{unit}"
                               f"{HELD_HINT.get(name, '')})")  # fmt: skip
            line += "; not determined by the keypoints, held at the prior: " + ", ".join(reasons)
        return f"{line}; level error {self.rms_px:.1f} px"


def level_heights(body: BodyModel, cfg: CameraEstimateConfig) -> np.ndarray:
    """(L,) height of each level above the soles in the body's rest pose (mean shape; canonical +Y up)."""
    from mocon.kinematic.fit import FitConfig, foot_points  # local: fit imports camera modules

    shape = body.zero_shape().to(torch.float64)
    with torch.no_grad():
        out = body(torch.zeros(1, 24, 3, dtype=torch.float64), torch.zeros(1, 3, dtype=torch.float64), shape)
        sole = foot_points(body, out, shape, FitConfig.default())
    kp_up = out.keypoints[0, :, 1].numpy()
    heights = np.array([kp_up[level["keypoints"]].mean() for level in cfg.levels])
    heights -= float(sole[0, :, 1].min())
    heights[0] += cfg.ground_level_lift_m
    return heights


def camera_rotation(pitch: float, roll: float) -> np.ndarray:
    """World->camera rotation of a camera heading +Y, pitched down by ``pitch``, rolled by ``roll`` (rad)."""
    w = np.array([0.0, math.cos(pitch), -math.sin(pitch)])
    r = np.array([1.0, 0.0, 0.0])
    d = np.cross(w, r)
    return np.stack([math.cos(roll) * r + math.sin(roll) * d, -math.sin(roll) * r + math.cos(roll) * d, w])


def _level_pixels(kp: np.ndarray, cfg: CameraEstimateConfig) -> tuple[np.ndarray, np.ndarray]:
    """(T, L, 2) level pixels and (T, L) whether all of each level's keypoints are seen."""
    seen = kp[..., 2] >= cfg.min_confidence
    idx = [level["keypoints"] for level in cfg.levels]
    pix = np.stack([kp[:, i, :2].mean(axis=1) for i in idx], axis=1)
    ok = np.stack([seen[:, i].all(axis=1) for i in idx], axis=1)
    return pix, ok


def _initial(pix: np.ndarray, ok: np.ndarray, z: np.ndarray, f0: float, centre: np.ndarray, pitch: float,
             cfg: CameraEstimateConfig) -> np.ndarray:  # fmt: skip
    """Parameters for a start at ``pitch``: depth of each frame from its stack's pixel length at ``f0``,
    the ground point below the back-projected ground level, the height that puts it on the ground."""
    top = np.where(ok, z[None], -np.inf).argmax(axis=1)
    rows = np.arange(len(pix))
    length = np.linalg.norm(pix[:, 0] - pix[rows, top], axis=-1)
    depth = f0 * (z[top] - z[0]) / np.maximum(length, 1.0)
    rays = np.concatenate([(pix[:, 0] - centre) / f0, np.ones((len(pix), 1))], axis=-1)
    ground = (rays * depth[:, None]) @ camera_rotation(pitch, 0.0)  # world offsets from the centre
    lo, hi = cfg.bounds["height_m"]
    h = float(np.clip(np.median(z[0] - ground[:, 2]), lo, hi))
    y = np.maximum(ground[:, 1], 2 * MIN_GROUND_DISTANCE)
    return np.concatenate([[math.log(f0), pitch, 0.0, math.log(h)], ground[:, 0], y, np.zeros(2 * len(y))])


def walking_speed(ground: np.ndarray, times: np.ndarray, window_s: float) -> float:
    """The speed (m/s) of (T, 2) ground points at ``times`` (s): the median over windows of ``window_s``
    (starting at every point) of the speed of a least-squares straight line through the window's
    points, robust to a detector that jumps to another person for a while. 0 with fewer than 3 points
    in every window."""
    speeds = []
    for t0 in times:
        inside = (times >= t0) & (times <= t0 + window_s)
        if inside.sum() < 3 or times[inside][-1] - t0 < 0.5 * window_s:
            continue
        t = times[inside] - times[inside].mean()
        slope = t @ (ground[inside] - ground[inside].mean(axis=0)) / (t @ t)
        speeds.append(float(np.linalg.norm(slope)))
    return float(np.median(speeds)) if speeds else 0.0


def _height_at_speed(
    grid: np.ndarray, chi2: np.ndarray, speed: np.ndarray, ws: dict[str, Any]
) -> float | None:
    """The height of the profile (heights ``grid``, the data's chi^2 and the walking speed at each) at
    which the speed is ``speed_mps``, interpolated in log-log between neighbouring heights that the
    keypoints allow (chi^2 within ``max_delta_chi2`` of the best); the crossing nearest the best height.
    None where the speed barely depends on the height there or never reaches ``speed_mps``."""
    allowed = (chi2 <= chi2.min() + float(ws["max_delta_chi2"])) & (speed > 0)
    idx = np.flatnonzero(allowed)
    if len(idx) < 2:
        return None
    lh, lv = np.log(grid), np.log(np.maximum(speed, 1e-9))
    if abs(lv[idx[-1]] - lv[idx[0]]) / (lh[idx[-1]] - lh[idx[0]]) < float(ws["min_sensitivity"]):
        return None
    target, best = math.log(float(ws["speed_mps"])), int(np.argmin(chi2))
    crossings = []
    for i in idx[:-1]:
        if allowed[i + 1] and (lv[i] - target) * (lv[i + 1] - target) <= 0 and lv[i] != lv[i + 1]:
            a = (target - lv[i]) / (lv[i + 1] - lv[i])
            crossings.append((abs(i + a - best), lh[i] + a * (lh[i + 1] - lh[i])))
    return math.exp(min(crossings)[1]) if crossings else None


def estimate_camera(
    keypoints: np.ndarray, width: int, height: int, body: BodyModel, cfg: CameraEstimateConfig | None = None,
    fps: float | None = None,
) -> CameraEstimate:
    """The camera (module docstring) from (T, 17, 3) keypoints x, y, confidence of a ``width`` x ``height``
    video of one person on the ground; ``fps`` (the keypoints' frame rate) lets the walking speed set a
    height the keypoints leave open. Raises :class:`NoCameraEstimate` when too few frames count."""
    cfg = cfg or CameraEstimateConfig.default()
    kp = np.asarray(keypoints, dtype=np.float64)
    if kp.ndim != 3 or kp.shape[1:] != (NUM_KEYPOINTS, 3):
        raise MoconError(f"keypoints must be (T, {NUM_KEYPOINTS}, 3), got {kp.shape}")
    pix, ok = _level_pixels(kp, cfg)
    names = [str(level["name"]) for level in cfg.levels]
    use = ok[:, 0] & (ok.sum(axis=1) >= cfg.min_levels)
    if use.sum() < cfg.min_frames:
        raise NoCameraEstimate(
            f"only {int(use.sum())} of {len(kp)} frames show the {names[0]} and {cfg.min_levels - 1} more of "
            f"{', '.join(names[1:])} (confidence >= {cfg.min_confidence}); at least {cfg.min_frames} needed"
        )
    frames = np.flatnonzero(use)
    if len(frames) > cfg.max_frames:
        frames = frames[np.linspace(0, len(frames) - 1, cfg.max_frames).round().astype(int)]
    pix, ok = pix[frames], ok[frames]
    z = level_heights(body, cfg)
    f0 = fov_focal(width, height)
    centre = np.array([width / 2.0, height / 2.0])
    T, L = ok.shape
    above = np.arange(L)[None] > 0  # the levels above the ground one
    pr, bd = cfg.prior, cfg.bounds
    mu = np.array([math.log(f0), math.radians(pr["pitch_deg"]), 0.0, math.log(pr["height_m"])])
    sigma = np.array([pr["focal_log_sigma"], math.radians(pr["pitch_sigma_deg"]),
                      math.radians(pr["roll_sigma_deg"]), pr["height_log_sigma"]])  # fmt: skip

    def project(p: np.ndarray) -> np.ndarray:
        f, pitch, roll, h = math.exp(p[0]), p[1], p[2], math.exp(p[3])
        R = camera_rotation(pitch, roll)
        g = p[NUM_CAMERA_PARAMS:].reshape(4, T)  # x, y of the ground point; the body's offset from it
        x = g[0, :, None] + np.where(above, g[2, :, None], 0.0)
        y = g[1, :, None] + np.where(above, g[3, :, None], 0.0)
        xc = np.stack(np.broadcast_arrays(x, y, z[None] - h), axis=-1) @ R.T
        return f * xc[..., :2] / np.maximum(xc[..., 2:], MIN_DEPTH) + centre

    def residuals(p: np.ndarray) -> np.ndarray:
        r = np.where(ok[..., None], (project(p) - pix) / cfg.pixel_sigma, 0.0)
        robust = r * np.sqrt(2.0 / (np.sqrt(1.0 + r * r) + 1.0))  # squares to soft-L1 2(sqrt(1+r^2)-1)
        offset = p[NUM_CAMERA_PARAMS + 2 * T :] / cfg.body_offset_sigma_m
        return np.concatenate([robust.reshape(-1), offset, (p[:NUM_CAMERA_PARAMS] - mu) / sigma])

    n_data = 2 * T * L
    sparsity = lil_matrix((n_data + 2 * T + NUM_CAMERA_PARAMS, NUM_CAMERA_PARAMS + 4 * T), dtype=int)
    sparsity[:n_data, :NUM_CAMERA_PARAMS] = 1
    rows = np.arange(n_data).reshape(T, 2 * L)
    for block in range(4):
        sparsity[rows.reshape(-1), np.repeat(NUM_CAMERA_PARAMS + block * T + np.arange(T), 2 * L)] = 1
    offsets = NUM_CAMERA_PARAMS + 2 * T + np.arange(2 * T)
    sparsity[n_data + np.arange(2 * T), offsets] = 1
    sparsity[n_data + 2 * T + np.arange(NUM_CAMERA_PARAMS), np.arange(NUM_CAMERA_PARAMS)] = 1
    lower = np.concatenate([[math.log(f0 * bd["focal_scale"][0]), math.radians(bd["pitch_deg"][0]),
                             math.radians(bd["roll_deg"][0]), math.log(bd["height_m"][0])],
                            np.full(T, -np.inf), np.full(T, MIN_GROUND_DISTANCE),
                            np.full(2 * T, -np.inf)])  # fmt: skip
    upper = np.concatenate([[math.log(f0 * bd["focal_scale"][1]), math.radians(bd["pitch_deg"][1]),
                             math.radians(bd["roll_deg"][1]), math.log(bd["height_m"][1])],
                            np.full(4 * T, np.inf)])  # fmt: skip

    def solve(fixed: dict[int, float]) -> tuple[np.ndarray, Any]:
        """The least squares with the camera parameters ``fixed`` (index -> value) held: all parameters
        and the Jacobian of the residuals in the free ones at the solution."""
        free = np.array([i not in fixed for i in range(NUM_CAMERA_PARAMS)] + [True] * (4 * T))
        full = np.zeros(len(free))
        for i, v in fixed.items():
            full[i] = v

        def fun(q: np.ndarray) -> np.ndarray:
            full[free] = q
            return residuals(full)

        best = None
        for start in [fixed[1]] if 1 in fixed else [math.radians(a) for a in cfg.init_pitch_deg]:
            x0 = _initial(pix, ok, z, f0, centre, start, cfg)
            x0 = np.clip(x0, lower + 1e-9, upper - 1e-9)
            sol = least_squares(fun, x0[free], jac_sparsity=sparsity[:, free],
                                bounds=(lower[free], upper[free]), method="trf", x_scale="jac")  # fmt: skip
            if best is None or sol.cost < best.cost:
                best = sol
        assert best is not None
        full[free] = best.x
        return full.copy(), best.jac

    # Hold the parameters that the keypoints do not determine at their prior means, solve for the rest.
    p, jac = solve({})
    H = np.asarray((jac.T @ jac).todense())  # all free: the camera parameters come first
    std = np.sqrt(np.diag(np.linalg.solve(H, np.eye(len(H))[:, :NUM_CAMERA_PARAMS])[:NUM_CAMERA_PARAMS]))
    std_in_cfg_units = std / np.array([1.0, math.pi / 180.0, math.pi / 180.0, 1.0])  # log, deg, deg, log
    limit = np.array([cfg.max_posterior_std[name] for name in MAX_STD_FIELDS])
    held = np.flatnonzero(std_in_cfg_units > limit)
    fixed = {int(i): float(mu[i]) for i in held}
    if len(held):
        p, _ = solve(fixed)

    speed_used = None
    h_index = PARAM_NAMES.index("height")
    if h_index in fixed and fps:
        # the held height from the walking speed (module docstring): profile over heights
        ws = cfg.walking_speed
        times = frames / float(fps)
        lo, hi, n = float(ws["heights"][0]), float(ws["heights"][1]), int(ws["heights"][2])
        grid = np.geomspace(max(lo, bd["height_m"][0]), min(hi, bd["height_m"][1]), n)
        profile = [solve(fixed | {h_index: math.log(h)})[0] for h in grid]
        # the data's chi^2 (level residuals and body offsets, not the camera priors) along the profile
        chi2 = np.array([float(np.sum(residuals(q)[:-NUM_CAMERA_PARAMS] ** 2)) for q in profile])
        window = float(ws["window_s"])  # the ground points x_t, y_t of each solution
        speed = np.array([walking_speed(q[NUM_CAMERA_PARAMS:].reshape(4, T)[:2].T, times, window)
                          for q in profile])  # fmt: skip
        h_walk = _height_at_speed(grid, chi2, speed, ws)
        if h_walk is not None:
            p, _ = solve(fixed | {h_index: math.log(h_walk)})
            speed_used = float(ws["speed_mps"])
    err = np.linalg.norm(project(p) - pix, axis=-1)[ok]
    f, pitch, roll, h = math.exp(p[0]), p[1], p[2], math.exp(p[3])
    R = camera_rotation(pitch, roll)
    K = np.array([[f, 0.0, centre[0]], [0.0, f, centre[1]], [0.0, 0.0, 1.0]])
    camera = Camera(K=K, R=R, t=-R @ np.array([0.0, 0.0, h]), width=width, height=height)
    why = {PARAM_NAMES[i]: float(std_in_cfg_units[i]) for i in held}
    return CameraEstimate(camera, h, math.degrees(pitch), math.degrees(roll), f, T,
                          float(np.sqrt(np.mean(err**2))), why, cfg.max_posterior_std,
                          speed_used)  # fmt: skip


def camera_from_detections(track: KeypointTrack, body: BodyModel, out_dir: Path) -> Camera:
    """The estimated camera of ``track``, printed (one line) and written to ``out_dir`` /
    :data:`ESTIMATED_CAMERA_FILE`; when there is none, the default camera with a warning saying why."""
    if not (track.width and track.height):
        raise MoconError(f"{track.source}: no image size in the keypoint file; pass --camera CAMERA.json")
    width, height = int(track.width), int(track.height)
    try:
        est = estimate_camera(track.keypoints, width, height, body, fps=track.fps)
    except NoCameraEstimate as exc:
        print(f"warning: {track.source}: no camera estimate ({exc}); assuming a level camera 1 m above "
              "the ground with the image-size focal length", file=sys.stderr)  # fmt: skip
        return Camera.default_for_image(width, height)
    path = Path(out_dir) / ESTIMATED_CAMERA_FILE
    est.camera.save(path)
    print(f"{est.summary()} -> {path}")
    return est.camera
