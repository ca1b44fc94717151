"""A scene's `[[disturbances]]`, done to a running simulation through its hooks, each
written to its `events` when it happens.

- `push`: an impulse at a body's centre of mass, given at once as the velocity change it
  makes (`Backend.push`: M⁻¹ Jᵀ J_imp), at the first control tick at or after its time,
  before the state is read: the controller sees the pushed creature, and the recorded
  momentum steps by the impulse between two samples. The body is the creature's trunk
  (its root), or a [[creatures]] entry's by its name, or the moving scene body `target`
  names (`board3`, `bridge_rope`, `branch5`). A `magnitude` pushes horizontally,
  `heading_deg` counter-clockwise from the walking direction, or at a heading drawn from
  `seed`; with `t_end` its time is drawn from [t, t_end] by the same seed.
- `wind`: over [t, t_end] every moving body (the supports, the creatures, cloth nodes) is
  accelerated along `direction` by `acceleration` × (1 + `gust` × n(t)), at least 0: a
  force m·a on each body, a uniform field, set beside gravity (`Backend.set_field`). n is
  a seeded random signal: standard normal values every `gust_seconds`, linear between.
  The field is held over each control period at its value at the period's middle.
- `shake`: the anchors of a support (the bridge's posts, a rod's ends) move by
  `amplitude` × sin(2π `frequency` (time − t)) along `axis`, over [t, t_end] rounded up to
  a whole half period, so they come back to rest. The support is built hanging from a
  mocap anchor (`mjcf._shaken_base`) that drags it through its constraints; the anchor
  is set each control period at its middle's displacement.

Every draw comes from the entry's own seed: a run is the same each time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from skitter.config.scene import Disturbance
from skitter.errors import ConfigError

if TYPE_CHECKING:
    from skitter.controller import Tick
    from skitter.simulation import Simulation

__all__ = ["Disturbances", "Push", "Shake", "Wind", "push_impulse"]

# The defaults of keys left unset (config.scene.Disturbance).
GUST = 0.0
GUST_SECONDS = 0.5
SEED = 0
_EARLY = 1e-9  # seconds: a tick this close before a time is at it


@dataclass(frozen=True)
class Push:
    time: float  # simulated seconds
    body: int  # engine id
    impulse: np.ndarray  # (3,) N·s, world frame
    target: str  # as the event names it
    heading_deg: float | None  # drawn or given with a magnitude; None for a vector impulse


@dataclass(frozen=True)
class Wind:
    start: float
    end: float
    direction: np.ndarray  # (3,) unit
    acceleration: float  # m/s², the mean
    gust: float
    knots: np.ndarray  # (K,) the gust signal n at start + k × gust_seconds
    gust_seconds: float

    def at(self, time: float) -> np.ndarray:
        """The field's acceleration (3,) at `time` (zero outside the window)."""
        if not self.start <= time < self.end:
            return np.zeros(3)
        x = (time - self.start) / self.gust_seconds
        k = min(int(x), len(self.knots) - 2)
        n = self.knots[k] + (x - k) * (self.knots[k + 1] - self.knots[k])
        return self.direction * self.acceleration * max(0.0, 1.0 + self.gust * float(n))


@dataclass(frozen=True)
class Shake:
    start: float
    end: float  # rounded up to a whole half period after start
    row: int  # the anchor's mocap row
    rest: np.ndarray  # (3,) the anchor at rest
    axis: np.ndarray  # (3,) unit
    amplitude: float  # m
    frequency: float  # Hz

    def displacement(self, time: float) -> np.ndarray:
        """The anchors' displacement (3,) from rest at `time`."""
        if not self.start <= time <= self.end:
            return np.zeros(3)
        phase = 2.0 * math.pi * self.frequency * (time - self.start)
        return self.axis * self.amplitude * math.sin(phase)


def push_impulse(
    d: Disturbance, walk_dir: np.ndarray, up: np.ndarray
) -> tuple[np.ndarray, float, float | None]:
    """A push's impulse (3,) N·s, its time and its heading (degrees from the walking
    direction, counter-clockwise about up; None for an `impulse` given as a vector): a
    `magnitude` is horizontal, at `heading_deg` or a heading drawn from `seed`; with
    `t_end` the time is drawn from [t, t_end]. Both are drawn, in that order, always."""
    rng = np.random.default_rng(SEED if d.seed is None else d.seed)
    drawn_heading = float(rng.uniform(0.0, 360.0))
    drawn_time = float(rng.uniform(d.t, d.t_end)) if d.t_end is not None else d.t
    if d.impulse is not None:
        return np.asarray(d.impulse, float), drawn_time, None
    assert d.magnitude is not None  # config.disturbance_checks: one or the other
    heading = drawn_heading if d.heading_deg is None else d.heading_deg
    forward = walk_dir - (walk_dir @ up) * up
    forward /= np.linalg.norm(forward)
    left = np.cross(up, forward)
    h = math.radians(heading)
    return d.magnitude * (math.cos(h) * forward + math.sin(h) * left), drawn_time, heading


class Disturbances:
    """A simulation's disturbances, resolved once (ids, draws, gust signals) and done by
    its hooks: pushes before a control tick, wind and shaking before its physics steps."""

    def __init__(self, sim: Simulation) -> None:
        self.pushes: list[Push] = []
        self.winds: list[Wind] = []
        self.shakes: list[Shake] = []
        world, source = sim.backend, sim.run.scene_source
        trunks = _trunks(sim)
        walk_dir, up = sim.walk_dir, sim.world_up
        for i, d in enumerate(sim.scene.disturbances):
            where = f"disturbances[{i}]"
            if d.kind == "push":
                target = d.target or ""
                body = trunks[target] if target in trunks else world.body_id(target)
                if target not in trunks and target not in world.scenery_names:
                    raise ConfigError(source, f"{where}.target", _unknown(target, trunks, world))
                impulse, time, heading = push_impulse(d, walk_dir, up)
                self.pushes.append(Push(time, body, impulse, target or "trunk", heading))
            elif d.kind == "wind":
                assert d.t_end is not None and d.direction is not None  # checked on load
                assert d.acceleration is not None
                every = GUST_SECONDS if d.gust_seconds is None else d.gust_seconds
                rng = np.random.default_rng(SEED if d.seed is None else d.seed)
                knots = rng.standard_normal(math.ceil((d.t_end - d.t) / every) + 2)
                direction = np.asarray(d.direction, float)
                self.winds.append(
                    Wind(
                        d.t,
                        d.t_end,
                        direction / np.linalg.norm(direction),
                        d.acceleration,
                        GUST if d.gust is None else d.gust,
                        knots,
                        every,
                    )
                )
            else:
                assert d.t_end is not None and d.axis is not None and d.target is not None
                assert d.amplitude is not None and d.frequency is not None
                row, rest = world.anchor(d.target)
                assert row >= 0, "a shaken support is built on an anchor (mjcf._shaken_base)"
                half = 0.5 / d.frequency
                end = d.t + math.ceil((d.t_end - d.t) / half - 1e-9) * half
                axis = np.asarray(d.axis, float)
                self.shakes.append(
                    Shake(
                        d.t, end, row, rest, axis / np.linalg.norm(axis), d.amplitude, d.frequency
                    )
                )
        self._pushed = [False] * len(self.pushes)
        self._blowing = [False] * len(self.winds)
        self._shaking = [False] * len(self.shakes)
        self._field_on = False
        self._half_period = 0.5 * sim.control_dt

    def install(self, sim: Simulation) -> None:
        """Add its hooks to `sim`'s."""
        if self.pushes:
            sim.hooks.before_tick.append(self.before_tick)
        if self.winds or self.shakes:
            sim.hooks.before_physics.append(self.before_physics)

    def before_tick(self, sim: Simulation) -> None:
        """Give every push that is due its impulse, once."""
        now = sim.backend.time
        for k, p in enumerate(self.pushes):
            if self._pushed[k] or now < p.time - _EARLY:
                continue
            sim.backend.push(p.body, p.impulse)
            self._pushed[k] = True
            event: dict[str, Any] = {
                "t": now,
                "kind": "push",
                "target": p.target,
                "impulse": p.impulse.tolist(),
            }
            if p.heading_deg is not None:
                event["heading_deg"] = p.heading_deg
            sim.events.append(event)

    def before_physics(self, sim: Simulation, tick: Tick) -> None:
        """Set the wind's field and the shaken anchors for this control period, at its
        middle; each start is an event."""
        now = sim.backend.time
        middle = now + self._half_period
        if self.winds:
            field = np.zeros(3)
            for k, w in enumerate(self.winds):
                field += w.at(middle)
                if not self._blowing[k] and w.start <= middle < w.end:
                    self._blowing[k] = True
                    sim.events.append(
                        {
                            "t": now,
                            "kind": "wind",
                            "t_end": w.end,
                            "acceleration": w.acceleration,
                            "direction": w.direction.tolist(),
                            "gust": w.gust,
                        }
                    )
            on = bool(np.any(field != 0.0))
            if on or self._field_on:  # untouched outside the windows: gravity stays as built
                sim.backend.set_field(field)
            self._field_on = on
        for k, s in enumerate(self.shakes):
            if not s.start <= middle <= s.end + self._half_period:
                continue
            if not self._shaking[k]:
                self._shaking[k] = True
                sim.events.append(
                    {
                        "t": now,
                        "kind": "shake",
                        "t_end": s.end,
                        "amplitude": s.amplitude,
                        "frequency": s.frequency,
                        "axis": s.axis.tolist(),
                    }
                )
            sim.backend.move_anchor(s.row, s.rest + s.displacement(middle))


def _trunks(sim: Simulation) -> dict[str, int]:
    """The engine ids of the creatures' trunks (their roots), by the name a push gives: ""
    the (first) creature, and each [[creatures]] entry's name."""
    world = sim.backend
    if len(sim.walkers) == 1:
        return {"": world.body_id("creature")}
    ids = {w.name: world.body_id(f"{w.name}_creature") for w in sim.walkers}
    return {"": ids[sim.walkers[0].name], **ids}


def _unknown(target: str, trunks: dict[str, int], world: Any) -> str:
    """Why a push's target is bad: the bodies it may name."""
    names = [n for n in trunks if n] + list(world.scenery_names)
    shown = ", ".join(names[:24]) + (f", ... ({len(names)} in all)" if len(names) > 24 else "")
    return (
        f"no moving body {target!r} to push (leave it unset for the creature's trunk; "
        f"the scene's: {shown or 'none'})"
    )
