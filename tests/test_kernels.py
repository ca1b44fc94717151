"""The compiled CCD kernel (kernels/ccd.py) against its numpy reference, on the inputs real
runs give it, and on its own: reachable targets reached, limits kept.

The kernel is the default (`kinematics.COMPILED_CCD`); it differs from numpy by rounding only
(~1e-15: numpy's SIMD arctan2 and BLAS summation order). Some shipped scenes amplify such a
difference (the thread's sag by up to 40%), so their recorded figures are the kernel's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from skitter.config.load import load_run
from skitter.kinematics import LegChains
from skitter.simulation import Simulation

SCENES = ["bridge", "thread", "pole", "grass", "hammock"]
SECONDS = 3.0
TOLERANCE = 1e-9


def _recorded_calls(scene: str, monkeypatch: pytest.MonkeyPatch) -> list[tuple[Any, ...]]:
    """Every `LegChains.solve_local` call of a short run of `scene`: (chains, args), copied."""
    calls: list[tuple[Any, ...]] = []
    solve = LegChains.solve_local

    def record(self: LegChains, *args: Any) -> Any:
        targets, q0, chain, max_iterations, tolerance = args
        kept = None if chain is None else (chain[0].copy(), chain[1].copy())
        calls.append((self, targets.copy(), q0.copy(), kept, max_iterations, tolerance))
        return solve(self, *args)

    monkeypatch.setattr(LegChains, "solve_local", record)
    Simulation(load_run(scene)).execute(SECONDS)
    monkeypatch.undo()
    return calls


@pytest.mark.parametrize("scene", SCENES)
def test_kernel_equals_reference_on_recorded_calls(
    scene: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = _recorded_calls(scene, monkeypatch)
    assert len(calls) > 50, len(calls)
    assert any(c[3] is None for c in calls) and any(c[3] is not None for c in calls)
    worst = 0.0
    for chains, *args in calls:
        q, (points, axes), error, sweeps = chains.solve_local_compiled(*args)
        q_ref, (points_ref, axes_ref), error_ref, sweeps_ref = chains.solve_local_reference(*args)
        assert sweeps == sweeps_ref
        for got, want in ((q, q_ref), (points, points_ref), (axes, axes_ref), (error, error_ref)):
            assert got.shape == want.shape
            worst = max(worst, float(np.abs(got - want).max()))
    assert worst <= TOLERANCE, worst


@pytest.fixture(scope="module")
def chains() -> LegChains:
    return LegChains.from_config(load_run("bridge").creature)


def test_kernel_reaches_reachable_targets_within_limits(chains: LegChains) -> None:
    """Targets made by FK of in-limit angles are reached within 1 mm from a cold start, no
    angle leaves its limits, and the returned chain and error are those of the angles."""
    rng = np.random.default_rng(11)
    lo, hi = chains.limits[..., 0], chains.limits[..., 1]
    errors = []
    for _ in range(40):
        q_true = lo + (hi - lo) * rng.uniform(0.05, 0.95, size=lo.shape)
        targets = chains.local_chain(q_true)[0][:, -1]
        start = chains.local_chain(chains.rest)
        q, (points, axes), error, sweeps = chains.solve_local_compiled(
            targets, chains.rest, start, 300, 2e-4
        )
        assert sweeps >= 1
        assert (q >= lo).all() and (q <= hi).all()
        points_fk, axes_fk = chains.local_chain(q)
        assert np.allclose(points, points_fk, atol=1e-12, rtol=0)
        assert np.allclose(axes, axes_fk, atol=1e-12, rtol=0)
        assert np.allclose(error, np.linalg.norm(points_fk[:, -1] - targets, axis=-1), atol=1e-12)
        errors.append(error)
    errors_all = np.concatenate(errors)
    # CCD crawls in a few configurations; nearly every foot gets there.
    assert np.mean(errors_all <= 1e-3) >= 0.95, np.mean(errors_all <= 1e-3)


def test_kernel_keeps_limits_for_targets_out_of_reach(chains: LegChains) -> None:
    """A target far beyond the leg pulls the joints to their limits, never past them."""
    lo, hi = chains.limits[..., 0], chains.limits[..., 1]
    rng = np.random.default_rng(3)
    for _ in range(20):
        targets = rng.normal(0.0, 1.0, size=(chains.n_legs, 3))
        q, _, error, sweeps = chains.solve_local_compiled(targets, chains.rest, None, 30, 2e-4)
        assert sweeps == 30
        assert (q >= lo).all() and (q <= hi).all()
        assert (error > 1e-3).all()


def test_kernel_warm_start_on_target_runs_no_sweep(chains: LegChains) -> None:
    chain = chains.local_chain(chains.rest)
    q, (points, _), error, sweeps = chains.solve_local_compiled(
        chain[0][:, -1], chains.rest, chain, 20, 2e-4
    )
    assert sweeps == 0
    assert np.array_equal(q, chains.rest) and q is not chains.rest
    assert np.array_equal(points, chain[0]) and points is not chain[0]
    assert (error == 0.0).all()


def test_kernel_that_cannot_be_built_stops_the_run_in_one_line(
    chains: LegChains, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No silent fall-back to numpy: numba missing (or failing) is a one-line ConfigError."""
    import sys

    from skitter import kinematics
    from skitter.errors import ConfigError

    monkeypatch.setattr(kinematics, "_KERNEL", [])
    monkeypatch.setitem(sys.modules, "numba", None)
    monkeypatch.delitem(sys.modules, "skitter.kernels.ccd", raising=False)
    with pytest.raises(ConfigError) as raised:
        chains.solve_local_compiled(chains.rest_feet(), chains.rest, None, 5, 2e-4)
    message = str(raised.value)
    assert message.startswith("numba: the compiled kernel could not be built: ")
    assert f"numpy {np.__version__}" in message and "\n" not in message
