"""The creature's gait and leg measures as the controller uses them, at its scale.

They come resolved (morphology.py); the controller's own tolerances, written for scale 1,
go × scale like every length (similarity.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skitter.kinematics import LegChains
from skitter.morphology import Morphology

__all__ = ["IK_SWEEPS", "StepParams"]

IK_SWEEPS = 2  # at most, per tick, from the extrapolated angles; it stops at tolerance
_IK_TOLERANCE = 2e-4  # m at scale 1


@dataclass(frozen=True)
class StepParams:
    """Lengths (m), times (s) and speeds of stepping, at the creature's scale."""

    dt: float  # the control period
    period: float  # one gait cycle
    duty: float
    ik_tolerance: float
    step_height: float
    search_depth: float  # how far below its path's end a foot reaches for a support
    search_seconds: float  # how long the gait waits for searching feet
    body_height: float
    footholds: np.ndarray  # (L, 3) body frame: the nominal footholds
    # (L, 3) each in the frame of the trunk segment its leg hangs from, the frame it walks
    # the command in; `footholds` itself on a rigid trunk.
    own_footholds: np.ndarray
    reach: np.ndarray  # (L,) how far a foot may be from its hip
    max_stride: float
    max_speed: float  # fastest a foot may travel under the body
    max_yaw_rate: float
    search_step: float  # how far a SEARCH foot reaches down per tick
    touch_slack: float  # a surface this near below a landing foot is touched
    # A foot's radius: how far in front of a face a look starts, and how far behind its
    # last target a foot in the air checks its next move from (footholds.first_entry).
    clearance: float

    @classmethod
    def of(cls, morphology: Morphology, chains: LegChains, control_dt: float) -> StepParams:
        g = morphology.gait
        period = g.period
        step_height = g.step_height
        body_height = morphology.posture.body_height
        # C-ordered, as the compiled kernels are built for (another layout is another build).
        footholds = np.ascontiguousarray(chains.nominal_footholds(body_height))
        own = footholds
        if chains.segment.any():
            own = footholds - morphology.segment_origins[chains.segment]
        max_stride = g.stride_length
        # The whole stride within one stance.
        max_speed = max_stride / (g.duty_factor * period)
        swing_seconds = (1.0 - g.duty_factor) * period
        length = morphology.law.length  # for the tolerances, written for scale 1
        return cls(
            dt=control_dt,
            period=period,
            duty=g.duty_factor,
            ik_tolerance=_IK_TOLERANCE * length,
            step_height=step_height,
            search_depth=g.search_depth,
            search_seconds=g.search_seconds,
            body_height=body_height,
            footholds=footholds,
            own_footholds=own,
            reach=0.97 * chains.lengths.sum(axis=1),
            max_stride=max_stride,
            max_speed=max_speed,
            # Turning in place, the outermost nominal foothold moves fastest (on a trunk of
            # segments, each turns about its own joint).
            max_yaw_rate=max_speed / float(np.sqrt((own[:, :2] ** 2).sum(axis=1)).max()),
            search_step=2.0 * step_height / swing_seconds * control_dt,
            touch_slack=1e-3 * length,
            clearance=morphology.foot_radius,
        )
