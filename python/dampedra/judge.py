"""The independent judge of optimality: best responses and exploitability.

No grid method reaches this 8-D game, so a pair of strategies is judged by exploitation
(the project's theory page, "the judge"): fix one player's feedback strategy, let the
other play an open-loop plan of piecewise-constant thrust and heading, and optimise the
plan with CMA-ES on the closed-loop simulation's final distance (the attacker minimises,
reaching the target counts as 0; the defender maximises). Against a deterministic
feedback opponent an open-loop plan is as good as any feedback, so the gain found is a
lower bound on the true gain, and a positive gain is a concrete, replayable
counterexample. A pair is an approximate saddle for a state when neither side gains more
than the discretisation effect.

CMA-ES comes from the ``cma`` package (``pip install 'dampedra[analysis]'``).
"""

from __future__ import annotations

import contextlib
import math
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence, Union

import numpy as np

from . import _core
from ._validate import finite_scalar, nonnegative_int, positive_int
from .simulate import GameState, SimulationResult, _spec, simulate, strategy

__all__ = ["BestResponse", "Exploitability", "Plan", "best_response", "exploitability", "exploitability_many"]

ROLES = ("attacker", "defender")
#: Gains below this (relative to 1 + the baseline distance) are rounding: replaying the
#: responder's own controls as a plan differs from its feedback play in the last digits.
GAIN_ROUNDING = 1e-9
#: Segments of the coarse stage of the optimiser (see best_response).
COARSE_SEGMENTS = 8


def _cma():
    try:
        import cma  # noqa: PLC0415
    except ImportError:
        raise ImportError(
            "best responses need the 'cma' package (CMA-ES); install it with pip install 'dampedra[analysis]'"
        ) from None
    return cma


def _one_blas_thread():
    """A context in which BLAS runs on one thread, where ``threadpoolctl`` is installed
    (it comes with the ``analysis`` extra). CMA-ES's linear algebra is on matrices of a
    few dozen rows, and OpenBLAS's worker threads spin between its calls on the cores
    the core's parallel simulations need (7 % of the samples of a profiled best
    response)."""
    try:
        from threadpoolctl import threadpool_limits  # noqa: PLC0415
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def _positive_int(value: Any, name: str) -> int:
    return int(positive_int(value, name))


@dataclass(frozen=True, eq=False)
class Plan:
    """An open-loop plan: thrust and heading held over ``len(thrust)`` equal segments of
    ``horizon``; after the horizon the last segment's control is kept.

    Calling it with a :class:`GameState` gives ``(accel, heading)``, so a plan is a
    strategy for :func:`dampedra.simulate`.
    """

    thrust: np.ndarray
    heading: np.ndarray
    horizon: float

    @property
    def segments(self) -> int:
        return int(self.thrust.shape[0])

    def __call__(self, s: GameState) -> tuple[float, float]:
        k = min(int(s.t / self.horizon * self.segments), self.segments - 1)
        return float(self.thrust[k]), float(self.heading[k])

    def _core_plan(self) -> tuple:
        """The plan as the core's simulation takes it (the whole game then runs there)."""
        return (self.thrust.tolist(), self.heading.tolist(), float(self.horizon))

    def __repr__(self) -> str:
        return f"Plan(segments={self.segments}, horizon={self.horizon:.4g})"


@dataclass(frozen=True, eq=False)
class BestResponse:
    """The best response of ``role`` against a fixed feedback ``opponent``.

    Attributes
    ----------
    role : str
        The side that optimises (``"attacker"`` or ``"defender"``).
    baseline : float
        Final distance to the target when both players play their strategies.
    best : float
        Final distance when the responder plays ``plan`` (replaying the plan in
        :func:`dampedra.simulate` with the same settings gives exactly this number; where
        nothing beats the responder's own play, the plan is its own controls averaged per
        segment, and ``best`` may differ from ``baseline`` by their difference).
    gain : float
        ``max(0, baseline - best)`` for the attacker, ``max(0, best - baseline)`` for the
        defender: how much the responder gains, in its own favour.
    plan : Plan
        The responder's open-loop thrust and heading per segment.
    baseline_simulation, simulation : SimulationResult
    evaluations : int
        Simulations run by the optimiser.
    """

    role: str
    baseline: float
    best: float
    gain: float
    plan: Plan
    baseline_simulation: SimulationResult
    simulation: SimulationResult
    evaluations: int
    settings: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        return (f"BestResponse(role={self.role!r}, baseline={self.baseline:.6f}, best={self.best:.6f}, "
                f"gain={self.gain:.6f}, {self.plan!r}, evaluations={self.evaluations})")


@dataclass(frozen=True, eq=False)
class Exploitability:
    """Both best responses of one state, the Nash gap and the discretisation effect.

    ``discretisation`` is the change of the baseline final distance when dt and the
    capture radius are halved: a gain below it is within the simulation's own error.
    """

    attacker: BestResponse
    defender: BestResponse
    nash_gap: float
    discretisation: float

    def __repr__(self) -> str:
        return (f"Exploitability(attacker_gain={self.attacker.gain:.6f}, defender_gain={self.defender.gain:.6f}, "
                f"nash_gap={self.nash_gap:.6f}, discretisation={self.discretisation:.2e})")


def _horizon(game) -> float:
    """1.5 times the later of T* and the solution's terminal time: after T* the defender's
    disk holds the attacker's, so the game is decided well before."""
    ts = float(game.first_internal_tangency())
    sol = game.solve()
    return 1.5 * max(ts, sol.terminal_time if sol.terminal_time > 0 else 0.0, 1e-3)


def _as_strategy(s: Union[str, Callable], role: str) -> Callable:
    return s if callable(s) else strategy(s, role)


def _plan_from_controls(sim: SimulationResult, role: str, horizon: float, segments: int, u_max: float) -> np.ndarray:
    """The responder's own controls along ``sim``, averaged per segment, as CMA-ES
    coordinates (thrust fraction, heading)."""
    ctrl = sim.attacker_controls if role == "attacker" else sim.defender_controls
    t = sim.times[:-1]
    x = np.zeros(2 * segments)
    last = np.array([u_max, 0.0])
    for k in range(segments):
        m = (t >= k * horizon / segments) & (t < (k + 1) * horizon / segments)
        c = ctrl[m].mean(axis=0) if m.any() else last
        last = c
        x[2 * k] = min(1.0, math.hypot(*c) / u_max) if u_max > 0 else 0.0
        x[2 * k + 1] = math.atan2(c[1], c[0])
    return x


def best_response(
    game,
    role: str,
    opponent: Union[str, Callable] = "optimal",
    *,
    own: Union[str, Callable] = "optimal",
    segments: int = 24,
    evaluations: int = 2000,
    restarts: int = 4,
    dt: float = 0.01,
    capture_radius: float = 0.005,
    target_radius: Optional[float] = None,
    seed: int = 0,
    progress: bool = True,
) -> BestResponse:
    """The best open-loop response of ``role`` against the feedback ``opponent``.

    Parameters
    ----------
    game : Game
        The initial state.
    role : {"attacker", "defender"}
        The side that optimises.
    opponent : str or callable
        The other side's strategy, in closed loop (any name of :func:`dampedra.simulate`
        or a callable).
    own : str or callable
        The responder's own strategy: the baseline, and the first start of CMA-ES.
    segments : int
        Equal segments of the plan over the horizon ``1.5 max(T*, t_f)``.
    evaluations : int
        Simulations allowed in all: the responder's own play, up to 32 constant
        full-thrust headings (Normal plans), then CMA-ES coarse to fine: half of what is
        left over 8 long segments from the better of those, a quarter refining at
        ``segments``, the rest shared by ``restarts`` random coarse starts. The search
        ends early once the attacker's plan reaches the target: no plan can do better
        than 0 (``BestResponse.evaluations`` says how many were run).
    dt, capture_radius, target_radius
        Simulation settings (see :func:`dampedra.simulate`).
    seed : int
        Seeds CMA-ES and the random starts: the result depends on it only.
    progress : bool
        Show a progress bar.

    Returns
    -------
    BestResponse
    """
    from .game import Game

    if not isinstance(game, Game):
        raise TypeError(f"game must be a dampedra.Game, got {type(game).__name__}")
    if role not in ROLES:
        raise ValueError(f"role must be 'attacker' or 'defender', got {role!r}")
    segments = _positive_int(segments, "segments")
    evaluations = _positive_int(evaluations, "evaluations")
    nonnegative_int(restarts, "restarts")
    dt = finite_scalar(dt, "dt", positive=True)
    capture_radius = finite_scalar(capture_radius, "capture_radius", nonnegative=True)
    nonnegative_int(seed, "seed")
    cma = _cma()
    other = "defender" if role == "attacker" else "attacker"
    opp = _as_strategy(opponent, other)
    mine = _as_strategy(own, role)
    horizon = _horizon(game)
    u_max = game.attacker.max_accel if role == "attacker" else game.defender.max_accel
    sim_kw: dict = dict(dt=dt, capture_radius=capture_radius, target_radius=target_radius, t_max=horizon)

    def run(a, d) -> SimulationResult:
        return simulate(game, attacker=a, defender=d, **sim_kw)

    base = run(mine, opp) if role == "attacker" else run(opp, mine)
    baseline = 0.0 if base.ending == "target_reached" else base.final_distance
    sign = 1.0 if role == "attacker" else -1.0  # CMA-ES minimises sign * distance

    def plan_of(x: np.ndarray) -> Plan:
        x = np.asarray(x, dtype=float)
        return Plan(np.clip(x[0::2], 0.0, 1.0) * u_max, x[1::2].copy(), horizon)

    def outcome(p: Plan) -> tuple[float, SimulationResult]:
        sim = run(p, opp) if role == "attacker" else run(opp, p)
        return (0.0 if sim.ending == "target_reached" else sim.final_distance), sim

    opp_name = _spec(opp, other)
    tr = capture_radius if target_radius is None else finite_scalar(target_radius, "target_radius", nonnegative=True)
    a0 = (game.attacker.position, game.attacker.velocity, game.attacker.max_accel)
    d0 = (game.defender.position, game.defender.velocity, game.defender.max_accel)

    def evaluate(xs: Sequence[np.ndarray]) -> list:
        """The objective of many plans: in parallel in the core against a named opponent,
        one simulation at a time against a Python callable."""
        if not xs:
            return []
        plans = [plan_of(x) for x in xs]
        if opp_name is None:
            return [outcome(p)[0] for p in plans]
        th = np.ascontiguousarray([p.thrust for p in plans], dtype=float)
        he = np.ascontiguousarray([p.heading for p in plans], dtype=float)
        out = _core.simulate_plans(a0, d0, game.damping, game.target, role, opp_name, th, he, horizon, dt,
                                   capture_radius, tr, horizon, 0)
        return [float(v) for v in out]

    used = 0
    best_x = _plan_from_controls(base, role, horizon, segments, u_max)
    best_f = evaluate([best_x])[0]
    used += 1

    def optimal() -> bool:
        # reaching the target (final distance 0) is the attacker's best possible outcome
        return role == "attacker" and best_f <= 0.0

    # constant full-thrust headings (the Normal plans): a second structured start
    n_const = 0 if optimal() else min(32, max(0, evaluations - used) // 4)
    const_xs = [np.tile([1.0, -math.pi + 2.0 * math.pi * k / n_const], segments) for k in range(n_const)]
    for x, f in zip(const_xs, evaluate(const_xs)):
        used += 1
        if sign * f < sign * best_f:
            best_f, best_x = f, x.copy()
    rng = np.random.default_rng(seed)
    # Coarse to fine. The exploits found steer the play into a jump of T*: a coordinated
    # manoeuvre that CMA-ES finds far more reliably over a few long segments (in case 1,
    # 8 segments and 600 simulations gain 0.04-0.08 from three seeds; 24 segments and
    # 2000 simulations found nothing). Stages: half of what is left on COARSE segments
    # from the better of the own play and the best Normal plan, with wide steps; a
    # quarter refining the best at full resolution; the rest shared by `restarts` random
    # coarse starts.
    coarse = min(COARSE_SEGMENTS, segments)
    owner = np.minimum(np.arange(segments) * coarse // segments, coarse - 1)  # full -> coarse segment

    def up(xc: np.ndarray) -> np.ndarray:
        x = np.empty(2 * segments)
        x[0::2], x[1::2] = xc[0::2][owner], xc[1::2][owner]
        return x

    def down(x: np.ndarray) -> np.ndarray:
        first_of = np.searchsorted(owner, np.arange(coarse))
        xc = np.empty(2 * coarse)
        xc[0::2], xc[1::2] = x[0::2][first_of], x[1::2][first_of]
        return xc

    left = max(0, evaluations - used)
    stages: list = [("coarse", down(best_x), 1.5, left // 2 if restarts or segments > coarse else left)]
    if segments > coarse:
        stages.append(("fine", None, 0.5, left // 4 if restarts else left - left // 2))
    for _ in range(restarts):
        x0 = np.empty(2 * coarse)
        x0[0::2] = rng.uniform(0.5, 1.0, coarse)
        x0[1::2] = rng.uniform(-math.pi, math.pi) + rng.normal(0.0, 0.3, coarse)
        stages.append(("coarse", x0, 1.5, max(4, (left - sum(st[3] for st in stages)) // restarts)))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=evaluations, desc=f"best response ({role})", unit="sim", leave=False)
        bar.update(used)
    limits = contextlib.ExitStack()
    try:
        limits.enter_context(_one_blas_thread())
        for kind, x0, sigma, budget in stages:
            if used >= evaluations or budget < 2 or optimal():
                continue
            dim_seg = coarse if kind == "coarse" else segments
            lift = up if kind == "coarse" else (lambda x: x)
            start = best_x.copy() if x0 is None else x0
            es = cma.CMAEvolutionStrategy(
                start, sigma,
                {"bounds": [np.tile([0.0, -np.inf], dim_seg).tolist(), np.tile([1.0, np.inf], dim_seg).tolist()],
                 "seed": int(rng.integers(1, 2**31 - 1)), "verbose": -9, "maxfevals": min(budget, evaluations - used),
                 "tolfun": 1e-9, "tolx": 1e-9, "popsize": 12},
            )
            spent = 0
            while not es.stop() and used < evaluations and spent < budget and not optimal():
                xs = es.ask()
                allowed = min(len(xs), evaluations - used, budget - spent)
                xfs = [lift(np.asarray(x, dtype=float)) for x in xs[:allowed]]
                fs = []
                for xf, f in zip(xfs, evaluate(xfs)):
                    fs.append(sign * f)
                    used += 1
                    spent += 1
                    if sign * f < sign * best_f:
                        best_f, best_x = f, xf.copy()
                if len(fs) < len(xs):
                    break  # the budget ends inside a generation
                es.tell(xs, fs)
                if bar is not None:
                    bar.n = min(used, evaluations)
                    bar.refresh()
    finally:
        limits.close()
        if bar is not None:
            bar.close()
    plan = plan_of(best_x)
    best, sim = outcome(plan)
    gain = max(0.0, baseline - best) if role == "attacker" else max(0.0, best - baseline)
    if gain <= GAIN_ROUNDING * (1.0 + baseline):
        gain = 0.0  # no improvement beyond rounding
    return BestResponse(role=role, baseline=baseline, best=best, gain=gain, plan=plan, baseline_simulation=base,
                        simulation=sim, evaluations=used,
                        settings=dict(sim_kw, segments=segments, seed=seed, opponent=str(opponent)))


def exploitability(game, attacker: Union[str, Callable] = "optimal", defender: Union[str, Callable] = "optimal",
                   **kw) -> Exploitability:
    """Both best responses for the pair (``attacker``, ``defender``), the Nash gap (the
    larger gain) and the discretisation effect (the baseline's change when dt and the
    capture radius are halved). Keyword arguments go to :func:`best_response`."""
    ra = best_response(game, "attacker", defender, own=attacker, **kw)
    rd = best_response(game, "defender", attacker, own=defender, **kw)
    dt = kw.get("dt", 0.01)
    cr = kw.get("capture_radius", 0.005)
    tr = kw.get("target_radius")
    fine = simulate(game, attacker=_as_strategy(attacker, "attacker"), defender=_as_strategy(defender, "defender"),
                    dt=dt / 2, capture_radius=cr / 2, target_radius=None if tr is None else tr / 2,
                    t_max=ra.settings["t_max"])
    fine_d = 0.0 if fine.ending == "target_reached" else fine.final_distance
    return Exploitability(ra, rd, max(ra.gain, rd.gain), abs(fine_d - ra.baseline))


def _exploit_one(args):
    game, attacker, defender, kw = args
    return exploitability(game, attacker, defender, **kw)


def exploitability_many(games: Sequence, attacker: Union[str, Callable] = "optimal",
                        defender: Union[str, Callable] = "optimal", *, processes: Optional[int] = None,
                        client: Any = None, progress: bool = True, **kw) -> list:
    """:func:`exploitability` of many states in parallel: worker processes on this machine
    (``processes``, default all cores) or the workers of a ``dask.distributed.Client``.
    Results come back in the order of ``games``; Ctrl-C stops the pool."""
    games = list(games)
    n = (os.cpu_count() or 1) if processes is None else _positive_int(processes, "processes")
    kw = dict(kw, progress=False)
    jobs = [(g, attacker, defender, kw) for g in games]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(jobs), desc="exploitability", unit="state", leave=False)
    out: list = [None] * len(jobs)
    try:
        if client is not None:
            from dask.distributed import as_completed

            futs = {client.submit(_exploit_one, j, pure=False): i for i, j in enumerate(jobs)}
            try:
                for f in as_completed(list(futs)):
                    out[futs[f]] = f.result()
                    if bar is not None:
                        bar.update(1)
            except BaseException:
                client.cancel(list(futs))  # Ctrl-C (or an error): drop the remaining work
                raise
        else:
            if n == 1:
                for i, j in enumerate(jobs):
                    out[i] = _exploit_one(j)
                    if bar is not None:
                        bar.update(1)
            else:
                import multiprocessing

                # spawned, not forked: a forked child inherits the core's thread pool
                # without its threads and would wait for them forever
                pool = multiprocessing.get_context("spawn").Pool(n)
                try:
                    for i, r in enumerate(pool.imap(_exploit_one, jobs)):
                        out[i] = r
                        if bar is not None:
                            bar.update(1)
                    pool.close()
                except BaseException:
                    pool.terminate()  # Ctrl-C (or an error): stop the workers now
                    raise
                finally:
                    pool.join()
    finally:
        if bar is not None:
            bar.close()
    return out
