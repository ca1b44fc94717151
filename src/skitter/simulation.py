"""The run loop: settle the empty supports, place the creature (or each of a scene's
creatures), tick the controller (each one's), record.

Physics and control rates are separate: each control tick is followed by
physics_hz / control_hz engine steps. A run ends 'ok' when its time is up, 'fell' when the
dynamic body drops away from its footing or rolls over (its up turned more than 90° from
the kinematic up), 'penetrated' when a part of the dynamic creature sinks into a support
deeper than its size allows (it is being pushed or dragged through it), and 'diverged' on
non-finite state, an engine instability warning, or a body far outside the scene. Whatever
was recorded is kept.

Hooks (`Simulation.hooks`) let a caller watch a run without touching its internals: lists
of callables run, in the order added, before and after each control tick and before and
after each tick's physics steps. The recorder is one; the bench's replay records the
engine's inputs with another. Their time is counted in neither the controller's nor the
physics' seconds, and an empty list costs nothing but its loop.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from skitter.backend import Backend, Camera, World, make_backend
from skitter.backend.interface import DynamicState
from skitter.config.load import LoadedRun, Member
from skitter.config.names import field_of
from skitter.config.scene import MAX_PHYSICS_STEPS
from skitter.controller import HybridController, Tick
from skitter.disturbances import Disturbances
from skitter.errors import ConfigError, EngineError
from skitter.geometry import plane_axes
from skitter.kinematics import LegChains
from skitter.metrics import crowd_arrays
from skitter.morphology import Morphology, resolve
from skitter.overlays import Overlay, build_overlay
from skitter.recorder import Recorder
from skitter.steering import CommandSchedule, HeadingHold, PurePursuit
from skitter.watch import RunWatch

__all__ = ["Hooks", "RunResult", "Simulation", "Walker"]

FrameSink = Callable[[np.ndarray], None]
# Hook signatures: the simulation, then what that moment has.
BeforeTick = Callable[["Simulation"], None]
AfterTick = Callable[["Simulation", DynamicState, Tick, bool], None]  # state, tick, walking
BeforePhysics = Callable[["Simulation", Tick], None]
AfterPhysics = Callable[["Simulation", Tick, str, str], None]  # tick, status, reason


@dataclass
class Hooks:
    """What runs at the edges of every control tick (`Simulation.control_tick`) and of its
    physics steps (`Simulation.physics_steps`), in the order added:
    - before_tick(sim): before the state is read;
    - after_tick(sim, state, tick, walking): the state the controller read and what it
      decided; its inputs are set on the engine, no physics stepped yet. With several
      creatures it runs once for each, in turn; `sim.ticking` is the one;
    - before_physics(sim, tick): right before the control period's physics steps;
    - after_physics(sim, tick, status, reason): after them, with the run's status."""

    before_tick: list[BeforeTick] = field(default_factory=list)
    after_tick: list[AfterTick] = field(default_factory=list)
    before_physics: list[BeforePhysics] = field(default_factory=list)
    after_physics: list[AfterPhysics] = field(default_factory=list)


@dataclass
class RunResult:
    status: str  # ok | arrived | fell | penetrated | diverged
    reason: str
    arrays: dict[str, np.ndarray]
    info: dict[str, Any] = field(default_factory=dict)


def available_memory() -> int | None:
    """Bytes of memory available now (Linux), or None where that cannot be read."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _support_field(scene: Any) -> str:
    """The scene section holding its moving supports, for error messages."""
    for key in ("bridge", "cloth", "grass"):
        if getattr(scene, key) is not None:
            return key
    return "rods" if scene.rods else ""


def _check_bridge_gap(run: LoadedRun, morph: Morphology, chains: LegChains, rest: Any) -> None:
    """Refuse a creature too small to step from the first landing onto the bridge.

    The chain hangs from the first post on a spring along the span, which its weight
    stretches: the settled boards stand that far (plus a board's edge gap) from the landing.
    A creature crosses when neighbouring feet along its walk can stand on both sides at
    once: the gap must not exceed the largest spacing between neighbouring footholds along
    its walking heading, plus a foot's diameter (the spider at scale 0.07 crosses the
    packaged bridge's 7.4 mm, at 0.05 it stalls at the edge; a crab's footholds spread along
    its side, the way it walks)."""
    s = run.scene
    b = s.bridge
    assert s.start is not None  # a creature's run has its start
    if b is None or b.rope_stiffness <= 0 or s.start.position[0] >= b.start[0]:
        return
    if s.start.direction[0] <= 0:
        return  # walking away from the bridge
    slide = rest.qpos.get("bridge_rope")
    gap = (float(slide[0]) if slide is not None else 0.0) + 0.0075 * b.board_size[0]
    holds = chains.nominal_footholds(morph.posture.body_height)
    h = morph.walk_heading
    along = holds[:, 0] * math.cos(h) + holds[:, 1] * math.sin(h)
    spacing = float(np.diff(np.sort(along)).max()) if len(along) > 1 else 0.0
    step = spacing + 2.0 * morph.foot_radius
    if gap > step:
        smallest = math.ceil(100.0 * morph.scale * gap / step) / 100.0
        raise ConfigError(
            run.creature_source,
            "scale",
            f"at scale {morph.scale:g} the {morph.name} cannot step across the "
            f"{1000 * gap:.1f} mm gap "
            f"from the first landing to the boards ({run.scene_source}: bridge.rope_stiffness "
            f"stretches that far): neighbouring pairs of its feet are {1000 * step:.1f} mm "
            f"apart; use scale >= {smallest:g} or start it on the boards",
        )


@dataclass
class Walker:
    """One creature of a simulation: what it is, its own view of the engine, its controller
    and steering, where it started, and how its run stands."""

    name: str  # its [[creatures]] name; "" for a scene's lone creature
    run: LoadedRun  # the scene as it sees it (its start, command, goal) and its creature
    morphology: Morphology
    chains: LegChains
    backend: Backend  # its view of the world (the supports and queries are shared)
    controller: HybridController
    schedule: CommandSchedule
    start_up: np.ndarray
    walk_dir: np.ndarray
    start_delay: float  # it stands this long after `sim.stand_seconds`
    walk_from: float  # the time it starts walking
    pursuit: PurePursuit | None = None
    heading_hold: HeadingHold | None = None
    tick: Tick | None = None  # its last
    status: str = "ok"  # ok | arrived | fell | penetrated | diverged
    reason: str = ""
    arrived_at: float | None = None  # simulated seconds

    @property
    def body_length(self) -> float:
        return self.morphology.body_length


class Simulation:
    """One scene with its creature, or its creatures (`[[creatures]]`), in one engine model.
    Holds its own engine state: several can coexist.

    Each creature has its own controller, steering and view of the engine (`walkers`); all
    are ticked in turn each control tick, then the engine steps once for all. The run ends
    at the first creature that falls, sinks into a support or leaves the scene (its status
    is the run's, and the reason names it), on any engine instability, when the time is
    up, or when every creature has arrived at its goal (a creature that arrives stands
    until the others do). The attributes of one creature (`controller`, `morphology`,
    `chains`, `walk_dir`, `pursuit`, ...) are the first one's."""

    def __init__(
        self, run: LoadedRun, engine: str = "mujoco", overlays: frozenset[str] = frozenset()
    ) -> None:
        self.run = run
        self.overlays = overlays
        members = run.members or (Member("", run, 0.0, ""),)
        # Each creature at its scale, resolved once; the model and its controller read it.
        compiled = run.scene.sim.kernels == "compiled"
        bodies = []
        for member in members:
            morph = resolve(member.run.creature)
            bodies.append((morph, replace(LegChains.of(morph), compiled=compiled)))
        self.morphology, self.chains = bodies[0]
        # Below scale 1 the physics and control rates both follow the creature's time scale
        # √s (skitter/similarity.py): multiplied by the whole number nearest 1/√s. The
        # creatures of one scene share a scale (config.load).
        k = self.morphology.rate_factor
        sim = run.scene.sim
        if k > 1:
            sim = replace(sim, physics_hz=sim.physics_hz * k, control_hz=sim.control_hz * k)
        scene = self.scene = replace(run.scene, sim=sim) if k > 1 else run.scene
        self.physics_hz, self.control_hz = scene.sim.physics_hz, scene.sim.control_hz
        self.substeps = round(scene.sim.physics_hz / scene.sim.control_hz)
        self.control_dt = 1.0 / scene.sim.control_hz
        self.world_up = -np.asarray(scene.sim.gravity, float) / max(
            np.linalg.norm(scene.sim.gravity), 1e-12
        )
        self._crowd = [
            (f"{m.name}_", morph, chains)
            for m, (morph, chains) in zip(members, bodies, strict=True)
            if len(members) > 1
        ]
        empty = self._build(engine)
        empty.step(round(scene.sim.settle_seconds * scene.sim.physics_hz))
        problem = empty.instability()
        if problem:
            raise ConfigError(
                run.scene_source,
                _support_field(scene),
                f"the empty supports blew up while settling ({problem}); "
                "check their sizes, masses, stiffnesses and the physics rate",
            )
        self.rest_state = empty.support_state()
        empty.close()
        for member, (morph, chains) in zip(members, bodies, strict=True):
            _check_bridge_gap(member.run, morph, chains, self.rest_state)
        self.backend: World = self._build(engine, with_creature=True)
        self.backend.compiled = compiled
        self.backend.load_support_state(self.rest_state)
        self.walkers = [
            self._walker(member, morph, chains, view)
            for member, (morph, chains), view in zip(
                members, bodies, self.backend.creatures, strict=True
            )
        ]
        first = self.walkers[0]
        self.controller = first.controller
        self.schedule, self.pursuit = first.schedule, first.pursuit
        self.heading_hold = first.heading_hold
        self.start_up, self.walk_dir = first.start_up, first.walk_dir
        self.body_length = first.body_length
        # The height the supports are pinned at: the reference their sag is measured from.
        if scene.bridge is not None:
            self.anchor_height = scene.bridge.height
        elif scene.cloth is not None:
            self.anchor_height = scene.cloth.center[2]
        elif scene.grass is not None:
            self.anchor_height = scene.ground.height + scene.grass.height
        elif scene.rods:
            self.anchor_height = scene.rods[0].base[2] + scene.rods[0].radius
        else:
            self.anchor_height = scene.ground.height
        # A root this far from the origin has left the scene.
        extent = scene.ground.size + 2.0
        self.watch = RunWatch(self.backend, np.array([w.body_length for w in self.walkers]), extent)
        self._kin_roots = np.zeros((len(self.walkers), 3))  # the watch's inputs, each period
        self._kin_ups = np.zeros((len(self.walkers), 3))
        self._pursuing = any(w.pursuit is not None for w in self.walkers)
        # Where the loop's wall time goes (the bench's stage figures): reading the state and
        # the controllers, recording them, the engine's steps, the checks after them,
        # rendering.
        self.controller_seconds = 0.0
        self.recording_seconds = 0.0
        self.physics_seconds = 0.0
        self.status_seconds = 0.0
        self.render_seconds = 0.0
        self.manual_command: np.ndarray | None = None  # steers the first creature
        self.hooks = Hooks()
        self.ticking = first  # the creature whose control tick runs (the hooks' subject)
        # What happened during the run, each {"t": s, "kind": str, ...}: metrics.json `events`.
        self.events: list[dict[str, Any]] = []
        if scene.disturbances:  # pushes, wind, shaking: done by hooks (skitter/disturbances.py)
            Disturbances(self).install(self)

    def _walker(
        self, member: Member, morph: Morphology, chains: LegChains, view: Backend
    ) -> Walker:
        """One creature's controller and steering, the creature placed on its start."""
        own = member.run.scene
        scene = replace(own, sim=self.scene.sim) if own.sim is not self.scene.sim else own
        source = member.run.scene_source
        controller = HybridController(
            morph,
            chains,
            view,
            scene.control,
            self.control_dt,
            self.world_up,
            float(np.linalg.norm(scene.sim.gravity)),
            scene.command,
        )
        c = controller
        start = scene.start
        assert start is not None  # one creature's scene, or a member's, has its start
        start_up = self.world_up if start.up is None else np.asarray(start.up, float)
        walk_dir = np.zeros(3)
        walk_dir[: len(start.direction)] = start.direction
        walk_dir /= np.linalg.norm(walk_dir)
        walker = Walker(
            name=member.name,
            run=member.run,
            morphology=morph,
            chains=chains,
            backend=view,
            controller=controller,
            schedule=CommandSchedule(scene.command, c.max_speed),
            start_up=start_up / np.linalg.norm(start_up),
            walk_dir=walk_dir,
            start_delay=member.start_delay,
            walk_from=scene.sim.stand_seconds + member.start_delay,
        )
        where = f"{member.entry}.start.position" if member.entry else "start.position"
        try:
            controller.place(np.asarray(start.position), walk_dir, start_up)
        except ValueError as exc:
            raise ConfigError(source, where, str(exc)) from None
        assert c.posture is not None and c.walk_forward is not None  # placed above
        if scene.control.hold_heading:
            # The walking plane of the steering metrics (metrics.walking_plane).
            plane = plane_axes(walk_dir, walker.start_up)
            walker.heading_hold = HeadingHold(
                plane, c.walk_forward, scene.control.heading_gain, c.max_yaw_rate, self.control_dt
            )
        if scene.goal is not None:
            walker.pursuit = PurePursuit(
                scene.goal,
                c.posture.position,
                c.max_speed,
                0.8 * c.max_yaw_rate,
                c.params.body_height,
            )
        return walker

    def _build(self, engine: str, with_creature: bool = False) -> World:
        """The engine model of the scene (with the creatures, or the supports alone). An
        engine refusal is bad input: reported against the field it came from."""
        run = self.run
        try:
            if with_creature and self._crowd:
                return make_backend(engine, self.scene, crowd=self._crowd)
            if with_creature:
                return make_backend(engine, self.scene, self.morphology, self.chains)
            return make_backend(engine, self.scene)
        except EngineError as exc:
            owner = field_of(run, exc.element) if exc.element else None
            source, key = owner if owner else (run.scene_source, "")
            if not owner and with_creature:
                source, key = run.creature_source, "scale" if self.morphology.scale < 1 else ""
            raise ConfigError(source, key, f"the physics engine refused the model: {exc}") from None

    def check_budget(
        self, seconds: float, source: str = "command line", key: str = "--seconds"
    ) -> None:
        """Refuse, as bad input naming `source` and `key` (where `seconds` came from), a run
        shorter than one control step, of more physics steps than the limit, or whose record
        would not fit in the memory free now."""
        if seconds * self.control_hz < 1.0 - 1e-9:  # a run records one sample a control step
            raise ConfigError(
                source,
                key,
                f"{seconds:g} s is shorter than one control step ({1.0 / self.control_hz:.3g} s"
                f" at {self.control_hz:g} Hz): the run would record nothing",
            )
        settle = self.run.scene.sim.settle_seconds
        steps = (settle + seconds) * self.physics_hz
        if steps > MAX_PHYSICS_STEPS:
            raise ConfigError(
                source,
                key,
                f"{seconds:g} s at {self.physics_hz:g} Hz (after {settle:g} s of settling) is "
                f"{steps:.3g} physics steps, over the limit of {MAX_PHYSICS_STEPS:.3g}",
            )
        ticks = round(seconds * self.control_hz)
        per_tick = sum(Recorder.bytes_per_tick(*self._record_shape(w)) for w in self.walkers)
        need = ticks * per_tick
        # The record, its trimmed copy and the compressed write's buffers.
        need *= 3
        free = available_memory()
        if free is not None and need > 0.8 * free:
            raise ConfigError(
                source,
                key,
                f"{seconds:g} s would record about {need / 2**30:.1f} GiB, more than the "
                f"{free / 2**30:.1f} GiB of memory free; run shorter or at a lower control_hz",
            )

    def _record_shape(
        self, walker: Walker | None = None
    ) -> tuple[int, int, int, int, int, int, int, int]:
        """Legs, supports, joints (the most of any leg), appendage joints, trunk segments,
        bodies, moving scene bodies and cloth nodes, as recorded (of `walker`, default the
        first)."""
        w = walker if walker is not None else self.walkers[0]
        c, m = w.chains, w.morphology
        appendage_joints = sum(a.n_joints for a in m.appendages)
        return (
            c.n_legs,
            len(self.backend.support_names),
            c.n_joints,
            appendage_joints,
            len(m.segments),
            len(w.backend.part_names),
            len(self.backend.scenery_names),
            self.backend.cloth_node_count,
        )

    def _record_tables(self, w: Walker) -> tuple[np.ndarray | int, ...] | None:
        """The engine's tables a creature's rows are recorded from in one compiled call
        (recorder.py); None with the kernels off (the recorder's numpy then)."""
        if not self.backend.compiled:
            return None
        return (*self.backend.record_tables(), *w.backend.momentum_tables())

    def camera(self, lookat: np.ndarray) -> Camera:
        v = self.run.scene.video
        heading = np.degrees(np.arctan2(self.walk_dir[1], self.walk_dir[0]))
        return Camera(lookat, v.distance, heading + v.azimuth_deg, v.elevation_deg)

    def execute(
        self,
        seconds: float,
        frame_sink: FrameSink | None = None,
        progress: Callable[[float], None] | None = None,
    ) -> RunResult:
        scene = self.scene
        ticks = round(seconds * scene.sim.control_hz)
        recorders = {
            id(w): Recorder(ticks, *self._record_shape(w), tables=self._record_tables(w))
            for w in self.walkers
        }

        def record(sim: Simulation, state: DynamicState, tick: Tick, walking: bool) -> None:
            start = time.perf_counter()
            recorders[id(sim.ticking)].observe(sim, state, tick, walking)
            sim.recording_seconds += time.perf_counter() - start

        status, reason = "ok", ""
        next_frame = 0.0
        frame_dt = 1.0 / scene.video.fps
        cam_target: np.ndarray | None = None
        self.hooks.after_tick.append(record)
        wall_start = time.perf_counter()
        try:
            for i in range(ticks):
                state, tick, _ = self.control_tick()
                if frame_sink is not None and state.time >= next_frame - 1e-9:
                    cam_target = self._draw(frame_sink, self._look(), cam_target)
                    next_frame += frame_dt
                status, reason = self.physics_steps(tick)
                if progress is not None:
                    progress((i + 1) / ticks)
                if status != "ok":
                    break
        finally:
            self.hooks.after_tick.remove(record)
        wall = time.perf_counter() - wall_start
        for w in self.walkers:  # what each controller met (an edge: control/edge.py)
            named = {"creature": w.name} if self.run.members else {}
            self.events.extend({**e, **named} for e in w.controller.take_events())
        each = [self._arrays(w, recorders[id(w)]) for w in self.walkers]
        info = {
            "status": status,
            "wall_seconds": wall,
            "creature_mass_kg": self.backend.creature_mass,
            "body_length_m": self.body_length,
            "footholds_missed": dict(
                zip(self.chains.names, self.controller.missed.tolist(), strict=True)
            ),
            "controller_seconds": self.controller_seconds,
            "recording_seconds": self.recording_seconds,
            "physics_seconds": self.physics_seconds,
            "status_seconds": self.status_seconds,
            "render_seconds": self.render_seconds,
            "engine": {"name": self.backend.engine, "version": self.backend.engine_version},
            "gravity": float(np.linalg.norm(scene.sim.gravity)),
            "events": sorted(self.events, key=lambda e: e["t"]),
        }
        if not self.run.members:
            return RunResult(status, reason, each[0], info)
        info["creatures"] = [
            {
                "name": w.name,
                "creature": w.run.creature.name,
                "status": w.status,
                "reason": w.reason,
                "start_delay_s": w.start_delay,
                "arrived_at_s": w.arrived_at,
                "creature_mass_kg": w.backend.creature_mass,
                "body_length_m": w.body_length,
                "footholds_missed": dict(
                    zip(w.chains.names, w.controller.missed.tolist(), strict=True)
                ),
            }
            for w in self.walkers
        ]
        info["creature_mass_kg"] = sum(w.backend.creature_mass for w in self.walkers)
        return RunResult(status, reason, crowd_arrays([w.name for w in self.walkers], each), info)

    def _arrays(self, w: Walker, rec: Recorder) -> dict[str, np.ndarray]:
        """One creature's trajectory arrays, as a scene with it alone records them."""
        arrays = rec.arrays(
            w.backend.creature_momentum(),
            w.backend.creature_mass,
            np.asarray(self.scene.sim.gravity, float),
            self.control_dt,
        )
        # Joint slots a shorter leg does not have (its padding) are NaN, not angles.
        padding = w.chains.lengths == 0.0
        arrays["kin_q"][:, padding] = np.nan
        arrays["q"][:, padding] = np.nan
        arrays.update(
            leg_names=np.array(w.chains.names),
            appendage_joint_names=np.array(w.backend.appendage_joint_names),
            trunk_names=np.array([seg.name for seg in w.morphology.segments]),
            part_names=np.array(w.backend.part_names),
            scenery_names=np.array(self.backend.scenery_names),
            support_names=np.array(self.backend.support_names),
            surface_names=np.array(self.backend.surface_names),
            support_rest_pos=self.rest_state.support_pos,
            walk_dir=w.walk_dir,
            support_anchor_height=np.array(self.anchor_height),
            world_up=self.world_up,
            path=w.pursuit.path if w.pursuit is not None else np.zeros((0, 3)),
            gait_period=np.array(w.controller.clock.period),
            start_up=w.start_up,
            control_dt=np.array(self.control_dt),
            # The gait declared, and the body length: the gait metrics need nothing else.
            gait_phase_offsets=np.array(w.controller.clock.offsets, float),
            gait_duty=np.array(w.controller.clock.duty),
            gait_pattern=np.array(w.morphology.gait.pattern),
            body_length=np.array(w.body_length),
        )
        return arrays

    def control_tick(self) -> tuple[DynamicState, Tick, bool]:
        """One control tick: for each creature in turn, read its state, steer it, run its
        controller (the after_tick hooks see each one: `ticking` is it). No physics yet.
        Returns the first creature's state, tick and whether it walks."""
        for before in self.hooks.before_tick:
            before(self)
        first: tuple[DynamicState, Tick, bool] | None = None
        for w in self.walkers:
            start = time.perf_counter()
            state = w.backend.tick_state()  # valid through its next tick
            walking = state.time >= w.walk_from - 1e-9
            self._steer(w, state.time, walking)
            tick = w.tick = w.controller.tick(state, walking)
            self.controller_seconds += time.perf_counter() - start
            self.ticking = w
            for after in self.hooks.after_tick:
                after(self, state, tick, walking)
            if first is None:
                first = (state, tick, walking)
        self.ticking = self.walkers[0]
        assert first is not None
        return first

    def physics_steps(self, tick: Tick) -> tuple[str, str]:
        """The physics steps of one control period (for every creature at once), then the
        run's status and its reason. `tick` is the first creature's, for the hooks."""
        for before in self.hooks.before_physics:
            before(self, tick)
        start = time.perf_counter()
        self.backend.step(self.substeps)
        stepped = time.perf_counter()
        self.physics_seconds += stepped - start
        status, reason = self._run_status()
        self.status_seconds += time.perf_counter() - stepped
        for after in self.hooks.after_physics:
            after(self, tick, status, reason)
        return status, reason

    def _run_status(self) -> tuple[str, str]:
        """The run's status after a control period's steps: the engine's instability, else
        the first creature's that failed (the reason names it, where the scene names its
        creatures), else `arrived` once every creature has, else ok."""
        if len(self.walkers) == 1:  # views of its tick's: nothing copied
            tick = self.walkers[0].tick
            assert tick is not None  # it ticked before the steps
            kin_roots, kin_ups = tick.kin_root_pos[None], tick.kin_root_rot[None, :, 2]
        else:
            kin_roots, kin_ups = self._kin_roots, self._kin_ups  # (W, 3), filled in place
            for i, w in enumerate(self.walkers):
                assert w.tick is not None  # every creature ticked before the steps
                kin_roots[i] = w.tick.kin_root_pos
                kin_ups[i] = w.tick.kin_root_rot[:, 2]
        problem, verdicts = self.watch.after_period(kin_roots, kin_ups, self.control_dt)
        if problem:
            for w in self.walkers:
                w.status, w.reason = "diverged", problem
            return "diverged", problem
        if verdicts is self.watch.all_ok and not self._pursuing:
            return "ok", ""  # most periods: every check holds, and nothing to arrive at
        arrived = True
        for w, (status, reason) in zip(self.walkers, verdicts, strict=True):
            # An arrived creature stands, and is watched as before.
            if status != "ok":
                w.status, w.reason = status, reason
                named = f"{w.name}: {w.reason}" if self.run.members else w.reason
                return w.status, named
            if w.status == "ok" and w.pursuit is not None and w.pursuit.state.arrived:
                w.status, w.arrived_at = "arrived", self.backend.time
            arrived &= w.status == "arrived"
        return ("arrived", "") if arrived else ("ok", "")

    def _steer(self, w: Walker, time_s: float, walking: bool) -> None:
        """Hand a creature's controller this tick's command: the manual one when set (a
        viewer's keyboard, for the first creature), else from its path, else from its time
        table."""
        c = w.controller
        if self.manual_command is not None and w is self.walkers[0]:
            c.set_command(self.manual_command)
        elif w.pursuit is not None:
            forward = c.walk_forward
            assert c.posture is not None and forward is not None
            c.set_command(w.pursuit.update(c.posture.position, forward, c.posture.up))
        elif w.heading_hold is not None:
            forward = c.walk_forward
            assert forward is not None
            c.set_command(w.heading_hold.update(w.schedule.at(time_s), forward, walking))
        else:
            c.set_command(w.schedule.at(time_s))

    def _look(self) -> np.ndarray:
        """Where the camera looks: the kinematic root, or the middle of the creatures'."""
        roots = [w.tick.kin_root_pos for w in self.walkers if w.tick is not None]
        return roots[0] if len(roots) == 1 else np.mean(roots, axis=0)

    def _draw(
        self, frame_sink: FrameSink, look: np.ndarray, cam_target: np.ndarray | None
    ) -> np.ndarray:
        """Render one frame; the camera eases after the creature so the video does not jitter."""
        start = time.perf_counter()
        self.pose_display()
        cam_target = look.copy() if cam_target is None else cam_target + 0.15 * (look - cam_target)
        v = self.run.scene.video
        frame_sink(
            self.backend.render(self.camera(cam_target), v.width, v.height, overlay=self.overlay())
        )
        self.render_seconds += time.perf_counter() - start
        return cam_target

    def pose_display(self) -> None:
        """Pose every creature's kinematic copy (the displayed model) for a frame."""
        for w in self.walkers:
            w.controller.pose_display()

    def overlay(self, names: frozenset[str] | None = None) -> Overlay | None:
        """This moment's debug drawings (`names`, else the run's), or None if there are none:
        every creature's."""
        names = self.overlays if names is None else names
        if not names:
            return None
        drawn = Overlay()
        for w in self.walkers:
            path = w.pursuit.path if w.pursuit is not None else None
            feet = w.backend.read_state().foot_pos
            one = build_overlay(names, w.controller, feet, path)
            if len(self.walkers) == 1:
                return one
            drawn.ghost |= one.ghost
            drawn.lines += one.lines
            drawn.dots += one.dots
        return drawn
