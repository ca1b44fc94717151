"""The `skitter` command line. Bad input exits 2 with one line; a failed run exits 1."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

from skitter.errors import (
    EXIT_BAD_INPUT,
    EXIT_BROKEN_PIPE,
    EXIT_FAILED_RUN,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    ConfigError,
)

__all__ = ["main", "run_scene"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"skitter: error: command line: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="skitter", description="Arthropods walking on supports that move under them.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run a scene and write metrics, trajectory and video")
    run.add_argument("scene", help="packaged scene name (e.g. bridge) or path to a .toml file")
    run.add_argument("--creature", help="packaged creature name or path (default: the scene's)")
    run.add_argument("--seconds", type=float, help="simulated seconds (default: the scene's)")
    run.add_argument("--out", type=Path, help="output folder (default: out/SCENE)")
    run.add_argument(
        "--video", action=argparse.BooleanOptionalAction, default=True, help="write video.mp4"
    )
    run.add_argument(
        "--overlay",
        metavar="NAMES",
        help="draw debug overlays in the video, comma-separated: "
        "ghost, anchors, paths, posture, goal",
    )
    run.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scene field (sim.control_hz=50) or a creature field "
        "(creature.mass_scale=2); VALUE is read as TOML",
    )
    run.add_argument(
        "--export",
        choices=("gltf", "bvh", "all"),
        help="at the end of the run, export its motion into the run folder (skitter export)",
    )
    export = sub.add_parser("export", help="a run folder's motion as glTF (animation.glb), BVH")
    export.add_argument("run_dir", type=Path, help="a folder `skitter run` wrote")
    export.add_argument("--format", default="gltf", choices=("gltf", "bvh", "all"))
    export.add_argument(
        "--model",
        default="kinematic",
        choices=("kinematic", "dynamic"),
        help="the kinematic model (the one displayed, default) or the dynamic one",
    )
    export.add_argument("--fps", type=float, default=30.0, help="key frames per second (30)")
    export.add_argument(
        "--out", type=Path, help="the file (default: RUN_DIR/animation.glb, skeleton.bvh)"
    )
    report = sub.add_parser("report", help="plots and report.html of a run folder")
    report.add_argument("run_dir", type=Path, help="a folder `skitter run` wrote")
    view = sub.add_parser("view", help="walk the creature live in a window, steered by keys")
    view.add_argument("scene", help="packaged scene name or path to a .toml file")
    view.add_argument("--creature", help="packaged creature name or path")
    view.add_argument("--size", default="960x540", help="window size, WIDTHxHEIGHT")
    view.add_argument("--seconds", type=float, help="close after this many wall seconds")
    view.add_argument("--log", type=Path, help="write the viewer's log (JSON) here on exit")
    view.add_argument("--screenshot", type=Path, help="write the last frame (PNG) here")
    view.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    sweep = sub.add_parser("sweep", help="run a sweep spec's runs; results table, plots")
    sweep.add_argument("spec", type=Path, help="a sweep spec (.toml)")
    sweep.add_argument("--out", type=Path, help="the sweep folder (default: out/sweep-SPEC)")
    sweep.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    sweep.add_argument(
        "--ray",
        nargs="?",
        const="",
        metavar="ADDRESS",
        help="run on Ray: the cluster at ADDRESS, or without one a local Ray started for it",
    )
    sweep.add_argument(
        "--run-timeout", type=float, metavar="S", help="a run over S wall seconds is `timeout`"
    )
    sub.add_parser("list", help="list the packaged scenes and creatures")
    return p


class _Progress:
    """A one-line bar on a terminal; silent otherwise."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.enabled = sys.stderr.isatty()
        self.last = 0.0

    def __call__(self, fraction: float) -> None:
        now = time.monotonic()
        if not self.enabled or (now - self.last < 0.2 and fraction < 1.0):
            return
        self.last = now
        filled = int(30 * fraction)
        bar = "#" * filled + "-" * (30 - filled)
        sys.stderr.write(f"\r{self.label} [{bar}] {100 * fraction:5.1f}%")
        if fraction >= 1.0:
            sys.stderr.write("\n")
        sys.stderr.flush()


def run_scene(
    scene: str,
    creature: str | None = None,
    seconds: float | None = None,
    out: Path | None = None,
    video: bool = True,
    overrides: dict[str, Any] | None = None,
    progress: Any = None,
    overlays: frozenset[str] = frozenset(),
    watch: Callable[[], None] | None = None,
    export: str | None = None,
) -> dict[str, Any]:
    """Run one scene and publish its outputs (at `out`, default out/<scene name>); returns
    the metrics. Raises ConfigError. `skitter run` over the API (`skitter.api`).

    `watch` is called before every control tick; what it raises ends the run (the staged
    outputs are removed)."""
    from skitter.api import load, simulate
    from skitter.config.scene import MAX_SECONDS

    # Checked before the files are read, as the command line's own argument.
    if seconds is not None and not 0 < seconds <= MAX_SECONDS:
        raise ConfigError(
            "command line", "--seconds", f"must be in (0, {MAX_SECONDS:g}], got {seconds}"
        )
    run = load(scene, creature, overrides or {})
    target = out if out is not None else Path("out") / run.scene.name
    result = simulate(
        run,
        seconds,
        video,
        target,
        overlays=overlays,
        progress=progress,
        watch=watch,
        export=export,
        seconds_field=("command line", "--seconds"),
    )
    return result.metrics


def _view(args: argparse.Namespace) -> int:
    from skitter.config.load import load_run, parse_overrides

    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
        if width < 64 or height < 64:
            raise ValueError
    except ValueError:
        raise ConfigError(
            "command line", "--size", f"expected WIDTHxHEIGHT, got {args.size!r}"
        ) from None
    if args.seconds is not None and not args.seconds > 0:
        raise ConfigError("command line", "--seconds", f"must be positive, got {args.seconds}")
    run = load_run(args.scene, args.creature, parse_overrides(args.overrides))
    # A window's own GL context does the drawing; set before mujoco is first imported.
    os.environ.setdefault("MUJOCO_GL", "glfw")
    from skitter.backend.mujoco_window import WindowError
    from skitter.viewer import view

    try:
        result = view(run, width, height, args.seconds, args.log, args.screenshot)
    except WindowError as exc:
        sys.stderr.write(f"skitter: error: {exc}\n")
        return EXIT_BAD_INPUT
    print(f"viewer closed: {result['status']}")
    return EXIT_OK


def _sweep(args: argparse.Namespace, watch: Callable[[], None]) -> int:
    """`skitter sweep`: exit 0 when every run ended (ok or not: a fall is a result), 1 when
    some crashed or timed out."""
    from skitter.sweep.runner import run_sweep

    out = args.out if args.out is not None else Path("out") / f"sweep-{args.spec.stem}"
    outcome = run_sweep(args.spec, out, args.workers, args.ray, args.run_timeout, watch)
    from skitter.sweep.summary import summary_lines

    for line in summary_lines(outcome):
        print(line)
    failed = outcome.counts["crashed"] + outcome.counts["timeout"]
    return EXIT_FAILED_RUN if failed else EXIT_OK


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that staged outputs are cleaned up as on ^C."""


class _Signals:
    """SIGINT and SIGTERM for one `main` call.

    A handler raises at once; it also records the signal, and `check` (called every control
    tick) raises again, because an exception raised while Python runs a finaliser is
    swallowed, and the run would go on."""

    _STOPS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.received: int | None = None

    def handle(self, signum: int, frame: object) -> None:
        self.received = signum
        self.check()

    def check(self) -> None:
        if self.received == signal.SIGTERM:
            raise _Terminated
        if self.received == signal.SIGINT:
            raise KeyboardInterrupt

    @contextmanager
    def installed(self) -> Iterator[_Signals]:
        try:
            previous = {s: signal.signal(s, self.handle) for s in self._STOPS}
        except ValueError:  # not the main thread: leave signals alone
            yield self
            return
        # A parent may have left them blocked (the mask is inherited): they must reach us.
        mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, self._STOPS)
        try:
            yield self
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
            for s, handler in previous.items():
                signal.signal(s, handler)


def main(argv: list[str] | None = None) -> int:
    """The `skitter` command; returns its exit code. Nothing is printed before an error line:
    warnings raised while loading or running are held, not shown."""
    with _Signals().installed() as signals, warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        try:
            return _main(argv, signals.check)
        except BaseException as exc:
            # A signal's raise that lands inside a callback from C (a compiled kernel boxing
            # its result, say) comes out as another error (a SystemError): what was
            # received decides.
            if signals.received == signal.SIGTERM or isinstance(exc, _Terminated):
                sys.stderr.write("skitter: terminated; earlier outputs are untouched\n")
                return EXIT_TERMINATED
            if signals.received == signal.SIGINT or isinstance(exc, KeyboardInterrupt):
                sys.stderr.write("skitter: interrupted; earlier outputs are untouched\n")
                return EXIT_INTERRUPTED
            if isinstance(exc, BrokenPipeError):
                # The reader went away (`skitter list | head`): nothing is left to tell it.
                # Point stdout at nothing so that the interpreter's exit flush cannot fail.
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                return EXIT_BROKEN_PIPE
            if isinstance(exc, MemoryError):
                sys.stderr.write("skitter: error: out of memory; earlier outputs are untouched\n")
                return EXIT_INTERNAL
            if not isinstance(exc, Exception) or os.environ.get("SKITTER_DEBUG"):
                raise
            sys.stderr.write(
                f"skitter: internal error: {type(exc).__name__}: {_one_line(exc)} "
                "(a bug; SKITTER_DEBUG=1 shows where)\n"
            )
            return EXIT_INTERNAL


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:300]


def _main(argv: list[str] | None, watch: Callable[[], None]) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # --help (0), or a usage error already reported in one line
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    try:
        if args.command == "list":
            from skitter.config.load import packaged_names

            print("scenes:    " + ", ".join(packaged_names("scenes")))
            print("creatures: " + ", ".join(packaged_names("creatures")))
            return EXIT_OK
        if args.command == "sweep":  # first: its pool starts before the loader's imports
            return _sweep(args, watch)
        from skitter.config.load import parse_overrides
        from skitter.overlays import parse_overlays

        if args.command == "view":
            return _view(args)
        if args.command == "export":
            from skitter.export import export_run

            written = export_run(
                args.run_dir,
                args.format,
                args.model,
                args.fps,
                args.out,
                _Progress(f"skitter export {args.run_dir}"),
            )
            print("exported: " + ", ".join(str(p) for p in written))
            return EXIT_OK
        if args.command == "report":
            from skitter.report import write_report

            written = write_report(args.run_dir, _Progress(f"skitter report {args.run_dir}"))
            print("report: " + ", ".join(str(p) for p in written))
            return EXIT_OK

        overlays = parse_overlays(args.overlay)
        metrics = run_scene(
            args.scene,
            args.creature,
            args.seconds,
            args.out,
            args.video,
            parse_overrides(args.overrides),
            _Progress(f"skitter run {args.scene}"),
            overlays,
            watch,
            args.export,
        )
    except ConfigError as exc:
        sys.stderr.write(f"skitter: error: {_one_line(exc)}\n")
        return EXIT_BAD_INPUT
    out = args.out if args.out is not None else Path("out") / metrics["scene"]
    if "creatures" in metrics:
        distances = [c["distance_m"] for c in metrics["creatures"]]
        walked = f"{len(distances)} creatures, {min(distances):.3f} to {max(distances):.3f} m"
    else:
        walked = f"{metrics['distance_m']:.3f} m"
    print(
        f"{metrics['status']}: {walked} in {metrics['sim_seconds']:.2f} s "
        f"(realtime x{metrics['realtime_factor']:.1f}), weight on supports "
        f"{metrics['weight_support_ratio']:.2f}, sag {metrics['support_sag_m']['loaded_max']:.3f} m"
        f" -> {out}"
    )
    if metrics["status"] not in ("ok", "arrived"):
        print(f"run ended early: {metrics['reason']}", file=sys.stderr)
        return EXIT_FAILED_RUN
    return EXIT_OK
