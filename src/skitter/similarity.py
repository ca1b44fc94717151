"""How a creature's quantities follow its scale: dynamic (Froude) similarity.

A creature file is written for `scale` 1 and `mass_scale` 1. A creature at scale s under the
same gravity moves like the one at scale 1 seen through a lens when

    lengths × s,  masses × mass_scale·s³,  times × √s

so speeds go × √s, accelerations × 1 (g is kept), forces × mass_scale·s³, torques ×
mass_scale·s⁴ and rotational inertias × mass_scale·s⁵. This is the Froude rule biologists
use to compare animals of different sizes walking at one Froude number v² / (g·L). It is
applied once, by `skitter.morphology.resolve`, to:

- geometry: every length (segments, radii, attachments, stride, step height, body height,
  search depth, foot radius; the IK tolerances);
- masses × mass_scale·s³, joint armature × mass_scale·s⁵;
- joint PID: kp × mass_scale·s⁴, kd and the joints' passive damping × mass_scale·s⁴·⁵,
  ki × mass_scale·s³·⁵ (kp in N·m/rad, kd in N·m·s/rad, ki in N·m/(rad·s));
  the integral limit (rad·s) × √s;
- body PID (per kg): kp × 1/s, kd × 1/√s, ki × s⁻¹·⁵; its integral limit (m·s) × s·√s;
- grip: kp is in units of the tipping torque m·g·body_height (so it follows already),
  kd (seconds) × √s;
- gait: period and search_seconds × √s, so the speed limit goes × √s and a command given
  as a fraction of the nominal speed keeps its Froude number;
- the posture filter: `ema_factor` is per control tick at scale 1; its time constant × √s;
- contacts and foot constraints: time constants (solref) × √s, impedance widths (solimp)
  × s, so a foot sinks and slips by the same fraction of the body at every scale;
- the physics and control rates: the engine's fastest motion (a leg joint on its PD gains)
  has a period × √s, so below scale 1 both rates are multiplied by `rate_factor`, the
  whole number nearest 1/√s (6 at scale 0.03); above scale 1 they are kept (finer steps
  than similarity needs, which is only more accurate).

The scene (supports, gravity, its schedule and command) is never rescaled: only the creature
is. Scale 1 with mass_scale 1 leaves every number as written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from skitter.config.creature import CreatureConfig

__all__ = ["Similarity", "similarity"]


@dataclass(frozen=True)
class Similarity:
    """The factors of one creature's scale."""

    length: float  # s
    mass: float  # mass_scale × s³
    time: float  # √s

    @property
    def force(self) -> float:
        return self.mass  # mass × (length / time²), and length / time² is 1

    @property
    def torque(self) -> float:
        return self.mass * self.length

    @property
    def inertia(self) -> float:
        return self.mass * self.length * self.length

    @property
    def rate_factor(self) -> int:
        """Whole number the physics and control rates are multiplied by (1 from scale 1 up)."""
        return max(1, round(1.0 / self.time))

    def per_tick(self, factor: float) -> float:
        """An exponential filter's weight per control tick, written for scale 1 at the
        scene's control rate, at this scale's rate with its time constant × √s."""
        exponent = 1.0 / (self.rate_factor * self.time)
        if exponent == 1.0 or factor >= 1.0:
            return factor
        return 1.0 - (1.0 - factor) ** exponent


def similarity(c: CreatureConfig) -> Similarity:
    s = float(c.scale)
    return Similarity(length=s, mass=c.mass_scale * s**3, time=math.sqrt(s))
