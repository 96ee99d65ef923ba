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

A plan is judged by the worse of its plays at the step ``dt`` and at ``dt / 4``: a plan
found at one step can exploit that step (the opponent's control held over a step while
the plan slips past it) and gain nothing at a finer one, so a gain is reported only
where it holds at both. Several independent searches report their spread, and plans
found against one opponent can be tried against another (``transfer``).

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
from ._validate import ShapeError, as_float_array, finite_scalar, named_error, nonnegative_int, positive_int
from .persist import Record
from .simulate import GameState, SimulationResult, strategy_spec, simulate, strategy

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
class Plan(Record):
    """An open-loop plan: thrust and heading held over ``len(thrust)`` equal segments of
    ``horizon``; after the horizon the last segment's control is kept.

    Calling it with a :class:`GameState` gives ``(accel, heading)``, so a plan is a
    strategy for :func:`dampedra.simulate`.
    """

    thrust: np.ndarray
    heading: np.ndarray
    horizon: float

    def __post_init__(self) -> None:
        # sequences as float arrays (the plan's rules are checked where it is played)
        for name in ("thrust", "heading"):
            v = getattr(self, name)
            if not isinstance(v, np.ndarray) or v.dtype != np.float64:
                object.__setattr__(self, name, as_float_array(v, f"plan.{name}"))
            if getattr(self, name).ndim != 1 or getattr(self, name).size == 0:
                raise named_error(ShapeError(f"plan.{name} must be a 1-D sequence of at least one segment, "
                                             f"got shape {getattr(self, name).shape}"), f"plan.{name}")
        if self.thrust.shape != self.heading.shape:
            raise named_error(ShapeError(f"plan.heading must have one entry per segment of plan.thrust "
                                         f"({self.thrust.size}), got {self.heading.size}"), "plan.heading")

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

    def summary(self) -> str:
        """The segments' thrusts and headings, as text."""
        return (f"{self.segments} segments of {self.horizon / self.segments:.4g} over {self.horizon:.4g}: thrust "
                f"{float(self.thrust.min()):.4g} .. {float(self.thrust.max()):.4g}, heading "
                f"{float(self.heading.min()):.4g} .. {float(self.heading.max()):.4g} rad")


@dataclass(frozen=True, eq=False)
class BestResponse(Record):
    """The best response of ``role`` against a fixed feedback ``opponent``.

    Every number is judged at two steps: the search's ``dt`` and the fine step
    ``dt / refine`` (``settings["refine"]``, 4 by default). A plan's gain is the smaller
    of its gains at the two steps (each against the baseline at the same step), so a
    plan that only exploits the zero-order hold of one step gains nothing.

    Attributes
    ----------
    role : str
        The side that optimises (``"attacker"`` or ``"defender"``).
    baseline, baseline_fine : float
        Final distance to the target when both players play their strategies, at ``dt``
        and at the fine step (reaching the target counts as 0).
    best, best_fine : float
        Final distance when the responder plays ``plan``, at ``dt`` and at the fine step
        (replaying the plan in :func:`dampedra.simulate` with the same settings gives
        exactly these numbers; where nothing beats the responder's own play, the plan
        is its own controls averaged per segment, and ``best`` may differ from
        ``baseline`` by their difference).
    gain : float
        How much the responder gains, in its own favour, at the worse of the two steps:
        ``max(0, min(baseline - best, baseline_fine - best_fine))`` for the attacker,
        ``max(0, min(best - baseline, best_fine - baseline_fine))`` for the defender.
        With ``refine == 1`` it is the gain at ``dt`` alone.
    plan : Plan
        The responder's open-loop thrust and heading per segment: the best of all
        searches.
    searches : tuple of float
        The gain (as ``gain``) of the best plan of each independent search, in the order
        of their seeds; ``gain`` is the largest. Every search starts from the structured
        starts (the own play, the transfers, the constant headings), so their best is a
        floor of each; once a plan reaches the target at both steps no further search
        runs (nothing can do better), and the tuple holds the searches that ran.
    spread : float
        ``max(searches) - min(searches)``: how much the independent searches disagree
        (0 for a single search). A large spread says the search budget is too small for
        the gain to be trusted as more than a lower bound.
    transfers : tuple of float
        The gain (as ``gain``) of each plan given as ``transfer``, replayed against this
        opponent before the search.
    baseline_simulation, simulation, fine_simulation : SimulationResult
        The baseline at ``dt``, and the plan's play at ``dt`` and at the fine step.
    evaluations : int
        What the search spent, in plays at ``dt`` (a play at the fine step counts
        ``refine``; the baselines and the final replays are not counted).
    settings : dict
        The simulation settings and the search's parameters.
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
    baseline_fine: float = math.nan
    best_fine: float = math.nan
    searches: tuple = ()
    spread: float = 0.0
    transfers: tuple = ()
    fine_simulation: Optional[SimulationResult] = None

    def __repr__(self) -> str:
        return (f"BestResponse(role={self.role!r}, baseline={self.baseline:.6f}, best={self.best:.6f}, "
                f"gain={self.gain:.6f}, spread={self.spread:.6f}, {self.plan!r}, evaluations={self.evaluations})")

    def summary(self) -> str:
        """One line: the gain at the worse of the two steps, the baselines and the plan's
        distances at both, and the independent searches."""
        fine = self.settings.get("dt", math.nan) / self.settings.get("refine", 1)
        return (f"{self.role}'s best response: gain {self.gain:.4f} (baseline {self.baseline:.4f}, plan "
                f"{self.best:.4f} at dt {self.settings.get('dt', math.nan):g}; {self.baseline_fine:.4f}, "
                f"{self.best_fine:.4f} at {fine:g}); {len(self.searches)} searches, spread {self.spread:.4f}; "
                f"{self.evaluations} evaluations")


@dataclass(frozen=True, eq=False)
class Exploitability(Record):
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

    def summary(self) -> str:
        """Both best responses and the Nash gap, as text."""
        return (f"Nash gap {self.nash_gap:.6f} (discretisation {self.discretisation:.2e})\n"
                f"attacker: {self.attacker.summary()}\ndefender: {self.defender.summary()}")


def _horizon(game) -> float:
    """1.5 times the later of T* and the solution's terminal time: after T* the defender's
    disk holds the attacker's, so the game is decided well before."""
    ts = float(game.first_internal_tangency())
    sol = game.solve()
    return 1.5 * max(ts, sol.terminal_time if sol.terminal_time > 0 else 0.0, 1e-3)


def _as_strategy(s: Union[str, Callable], role: str, name: str = "strategy") -> Callable:
    """A strategy argument as a callable: a name is checked for ``role`` and becomes the
    core's strategy; a :class:`Plan` or any other callable plays itself."""
    if isinstance(s, str):
        try:
            return strategy(s, role)
        except ValueError as exc:
            raise type(exc)(f"{name}: {exc}") from None
    if not callable(s):
        raise TypeError(f"{name} must be a strategy name, a Plan or a callable, got {type(s).__name__}")
    return s


def _transfer_plans(transfer: Any, role: str) -> list:
    """The plans of ``transfer``: a :class:`Plan`, a :class:`BestResponse` of ``role``
    (its plan), or a sequence of them."""
    if transfer is None:
        return []
    items = [transfer] if isinstance(transfer, (Plan, BestResponse)) else None
    if items is None:
        if not isinstance(transfer, Sequence) or isinstance(transfer, str):
            raise TypeError(f"transfer must be a Plan, a BestResponse or a sequence of them, got "
                            f"{type(transfer).__name__}")
        items = list(transfer)
    plans = []
    for k, item in enumerate(items):
        if isinstance(item, BestResponse):
            if item.role != role:
                raise ValueError(f"transfer[{k}] is the {item.role}'s best response; the {role}'s is needed")
            item = item.plan
        if not isinstance(item, Plan):
            raise TypeError(f"transfer[{k}] must be a Plan or a BestResponse, got {type(item).__name__}")
        plans.append(item)
    return plans


def _plan_coordinates(plan: Plan, horizon: float, segments: int, u_max: float) -> np.ndarray:
    """A plan as CMA-ES coordinates (thrust fraction, heading) over ``segments`` equal
    segments of ``horizon``: each segment takes the plan's control at its midpoint."""
    mid = (np.arange(segments) + 0.5) * horizon / segments
    k = np.minimum((mid / plan.horizon * plan.segments).astype(int), plan.segments - 1)
    x = np.empty(2 * segments)
    x[0::2] = np.clip(np.asarray(plan.thrust, dtype=float)[k] / u_max, 0.0, 1.0) if u_max > 0 else 0.0
    x[1::2] = np.asarray(plan.heading, dtype=float)[k]
    return x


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
    refine: int = 4,
    searches: int = 1,
    transfer: Any = None,
    capture_radius: float = 0.005,
    target_radius: Optional[float] = None,
    seed: int = 0,
    progress: bool = True,
) -> BestResponse:
    """The best open-loop response of ``role`` against the feedback ``opponent``.

    A plan is judged by the worse (for the responder) of its plays at ``dt`` and at the
    fine step ``dt / refine``, each against the baseline at the same step: a plan that
    exploits the zero-order hold of one step (the opponent's control held over a step
    while the plan slips through) gains nothing, so a reported gain is a gain of the
    continuous game up to the discretisation measured between the two steps.

    Parameters
    ----------
    game : Game
        The initial state.
    role : {"attacker", "defender"}
        The side that optimises.
    opponent : str, Plan or callable
        The other side's strategy, in closed loop: any name of :func:`dampedra.simulate`,
        an open-loop :class:`Plan` or a callable ``(GameState) -> (accel, heading)``.
        Against a name every generation of CMA-ES is simulated in parallel in the core;
        against a plan or a callable the plans are played one at a time.
    own : str, Plan or callable
        The responder's own strategy: the baseline, and the first start of CMA-ES.
    segments : int
        Equal segments of the plan over the horizon ``1.5 max(T*, t_f)``.
    evaluations : int
        The search's budget, in plays at ``dt`` (a play at the fine step counts
        ``refine``, as its steps do): the responder's own play and the ``transfer``
        plans (judged at both steps), up to 32 constant full-thrust headings (Normal
        plans, at ``dt``), then ``searches`` independent searches sharing what is
        left. Each search runs CMA-ES coarse to fine: half of its share over 8 long
        segments from the best structured start with wide steps, a quarter refining
        the best at ``segments``, the rest shared by ``restarts`` random coarse starts
        (a stage ends early where CMA-ES converges). Every plan is played at ``dt``;
        one whose loss there beats the best judged plan so far (the only plans that can
        be the best) is played at the fine step too and ranked by its judged loss, the
        others by their loss at ``dt``. The search ends early once the attacker's plan
        reaches the target at both steps: no plan can do better
        (``BestResponse.evaluations`` says what was spent).
    dt : float
        The search's step (see :func:`dampedra.simulate`).
    refine : int
        The fine step is ``dt / refine`` (4: the plan's gain must hold at a quarter of
        the step); 1 judges at ``dt`` alone.
    searches : int
        Independent searches (their own random generators, from ``seed``) sharing the
        budget; the best plan of all is returned, each one's gain in
        ``BestResponse.searches`` and their spread in ``BestResponse.spread``. Each
        search gets ``1 / searches`` of the budget, so give ``evaluations`` in
        proportion: a search of half the default budget misses exploits that one of the
        whole budget finds (in case 1, seed 0: none against 0.033).
    transfer : Plan, BestResponse or a sequence of them, optional
        Plans of the same role found elsewhere, typically the exploits of another
        opponent (``best_response(game, "attacker", "optimal").plan`` tried against
        ``"robust"``): each is replayed against ``opponent`` (resampled to ``segments``
        over this horizon), its gain reported in ``BestResponse.transfers``, and the
        best of them and the own play starts the searches.
    capture_radius, target_radius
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
    restarts = int(nonnegative_int(restarts, "restarts"))
    dt = finite_scalar(dt, "dt", positive=True)
    refine = _positive_int(refine, "refine")
    n_searches = _positive_int(searches, "searches")
    capture_radius = finite_scalar(capture_radius, "capture_radius", nonnegative=True)
    tr = capture_radius if target_radius is None else finite_scalar(target_radius, "target_radius", nonnegative=True)
    seed = int(nonnegative_int(seed, "seed"))
    other = "defender" if role == "attacker" else "attacker"
    opp = _as_strategy(opponent, other, "opponent")
    mine = _as_strategy(own, role, "own")
    transfer_plans = _transfer_plans(transfer, role)
    cma = _cma()
    horizon = _horizon(game)
    u_max = game.attacker.max_accel if role == "attacker" else game.defender.max_accel
    steps = (dt,) if refine == 1 else (dt, dt / refine)  # the search's step and the fine step
    cost = (1, refine)  # a play at the fine step takes `refine` times the steps

    def sim_kw(h: float) -> dict:
        return dict(dt=h, capture_radius=capture_radius, target_radius=target_radius, t_max=horizon)

    def run(a, d, h: float) -> SimulationResult:
        return simulate(game, attacker=a, defender=d, **sim_kw(h))

    def distance(sim: SimulationResult) -> float:
        return 0.0 if sim.ending == "target_reached" else sim.final_distance

    bases = [run(mine, opp, h) if role == "attacker" else run(opp, mine, h) for h in steps]
    baseline = [distance(b) for b in bases]
    sign = 1.0 if role == "attacker" else -1.0  # CMA-ES minimises sign * distance

    def plan_of(x: np.ndarray) -> Plan:
        x = np.asarray(x, dtype=float)
        return Plan(np.clip(x[0::2], 0.0, 1.0) * u_max, x[1::2].copy(), horizon)

    def outcome(p: Plan, h: float) -> SimulationResult:
        return run(p, opp, h) if role == "attacker" else run(opp, p, h)

    opp_name = strategy_spec(opp, other)
    a0 = (game.attacker.position, game.attacker.velocity, game.attacker.max_accel)
    d0 = (game.defender.position, game.defender.velocity, game.defender.max_accel)
    used = 0

    def play(xs: Sequence[np.ndarray], level: int) -> list:
        """Final distances of many plans at ``steps[level]``: in parallel in the core
        against a named opponent, one simulation at a time against a plan or a Python
        callable."""
        nonlocal used
        if not xs:
            return []
        used += cost[level] * len(xs)
        plans = [plan_of(x) for x in xs]
        if not isinstance(opp_name, str):
            return [distance(outcome(p, steps[level])) for p in plans]
        th = np.ascontiguousarray([p.thrust for p in plans], dtype=float)
        he = np.ascontiguousarray([p.heading for p in plans], dtype=float)
        out = _core.simulate_plans(a0, d0, game.damping, game.target, role, opp_name, th, he, horizon, steps[level],
                                   capture_radius, tr, horizon, 0)
        return [float(v) for v in out]

    # losses (CMA-ES minimises): minus the responder's gain at one step, and minus the
    # smaller of its gains at both steps (the judged loss, never below the first)
    def loss_at(d: float, level: int) -> float:
        return sign * (d - baseline[level])

    def judge_both(xs: Sequence[np.ndarray], known: Optional[Sequence[float]] = None) -> list:
        """(loss at dt, judged loss) of plans (``known``: their losses at dt, already played)."""
        first = [loss_at(d, 0) for d in play(xs, 0)] if known is None else list(known)
        if len(steps) == 1:
            return [(f, f) for f in first]
        return [(f, max(f, loss_at(d, 1))) for f, d in zip(first, play(xs, 1))]

    def judge(xs: Sequence[np.ndarray], known: Optional[Sequence[float]] = None) -> list:
        """The judged loss of plans."""
        return [f for _, f in judge_both(xs, known)]

    best: dict = dict(loss=math.inf, x=None)  # the best judged plan of all searches
    mine_best: list = [math.inf]  # the best judged loss of the running search

    def offer(loss: float, x: np.ndarray) -> float:
        mine_best[0] = min(mine_best[0], loss)
        if loss < best["loss"]:
            best["loss"], best["x"] = loss, x.copy()
        return loss

    def screened(xs: Sequence[np.ndarray]) -> list:
        """The losses CMA-ES ranks plans by. Every plan is played at dt; a plan whose
        loss there beats the best judged loss so far is played at the fine step too and
        ranked by its judged loss (and offered as the best of all); the others are ranked
        by their loss at dt. The judged loss is never below the loss at dt, so no plan
        that could be the best is left unjudged, and a plan that gains only at dt (it
        exploits that step) is ranked by what it gains at the fine step."""
        first = [loss_at(d, 0) for d in play(xs, 0)]
        bar = best["loss"]
        need = sorted((i for i, f in enumerate(first) if f < bar), key=lambda i: first[i])
        if len(steps) > 1:
            need = need[: max(0, evaluations - used) // refine]  # the budget's end: the best at dt first
        fs = list(first)
        for i, f in zip(need, judge([xs[i] for i in need], [first[i] for i in need])):
            fs[i] = offer(f, xs[i])
        return fs

    # the lowest judged loss possible: the attacker's plan reaches the target at every step
    floor = max(loss_at(0.0, k) for k in range(len(steps))) if role == "attacker" else -math.inf

    def done() -> bool:
        return best["loss"] <= floor

    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=evaluations, desc=f"best response ({role})", unit="sim", leave=False)

    def tick() -> None:
        if bar is not None:
            bar.n = min(used, evaluations)
            bar.refresh()

    # the structured starts, judged once for all searches: the own play, the transfers
    own_x = _plan_from_controls(bases[0], role, horizon, segments, u_max)
    starts = [own_x] + [_plan_coordinates(p, horizon, segments, u_max) for p in transfer_plans]
    start_losses = [offer(f, x) for x, f in zip(starts, judge(starts))]
    transfers = tuple(max(0.0, -f) for f in start_losses[1:])
    archive: list = list(zip(start_losses, starts))  # (loss, plan): the searches' first starts
    # constant full-thrust headings (the Normal plans): a second structured start
    n_const = 0 if done() else min(32, max(0, evaluations - used) // 4)
    const_xs = [np.tile([1.0, -math.pi + 2.0 * math.pi * k / n_const], segments) for k in range(n_const)]
    archive += list(zip(screened(const_xs), const_xs))
    tick()
    # Coarse to fine. The exploits found steer the play into a jump of T*: a coordinated
    # manoeuvre that CMA-ES finds far more reliably over a few long segments (in case 1,
    # 8 segments and 600 simulations gain 0.04-0.08 from three seeds; 24 segments and
    # 2000 simulations found nothing).
    coarse = min(COARSE_SEGMENTS, segments)
    owner = np.minimum(np.arange(segments) * coarse // segments, coarse - 1)  # full -> coarse segment
    first_of = np.searchsorted(owner, np.arange(coarse))

    def up(xc: np.ndarray) -> np.ndarray:
        x = np.empty(2 * segments)
        x[0::2], x[1::2] = xc[0::2][owner], xc[1::2][owner]
        return x

    def down(x: np.ndarray) -> np.ndarray:
        xc = np.empty(2 * coarse)
        xc[0::2], xc[1::2] = x[0::2][first_of], x[1::2][first_of]
        return xc

    def cma_stage(rng, x0: np.ndarray, sigma: float, budget: int, on_coarse: bool, found: list) -> None:
        """CMA-ES from ``x0`` (coarse or full coordinates) on the screened losses within
        ``budget`` (in plays at dt), each plan and its loss kept in ``found``."""
        spent0 = used
        if budget < 2 or done():
            return
        dim_seg = coarse if on_coarse else segments
        lift = up if on_coarse else (lambda x: x)
        es = cma.CMAEvolutionStrategy(
            x0, sigma,
            {"bounds": [np.tile([0.0, -np.inf], dim_seg).tolist(), np.tile([1.0, np.inf], dim_seg).tolist()],
             "seed": int(rng.integers(1, 2**31 - 1)), "verbose": -9, "maxfevals": budget,
             "tolfun": 1e-9, "tolx": 1e-9, "popsize": 12},
        )
        while not es.stop() and not done():
            xs = es.ask()
            # a generation may cost up to 1 + refine plays at dt per plan: it runs while at
            # least its plays at dt fit
            allowed = min(len(xs), evaluations - used, budget - (used - spent0))
            if allowed <= 0:
                break
            xfs = [lift(np.asarray(x, dtype=float)) for x in xs[:allowed]]
            fs = screened(xfs)
            found.extend(zip(fs, xfs))
            tick()
            if len(fs) < len(xs):
                break  # the budget ends inside a generation
            es.tell(xs, fs)

    structured = best["loss"]  # the best judged loss of the structured starts
    limits = contextlib.ExitStack()
    by_search: list = []  # the judged loss of each search's best plan
    try:
        limits.enter_context(_one_blas_thread())
        share = max(0, evaluations - used) // n_searches
        for k in range(n_searches):
            if done():
                # a plan reached the target at every step (the own play, a transfer or an
                # earlier search's): nothing can do better
                if not by_search:
                    by_search.append(best["loss"])
                break
            rng = np.random.default_rng([seed, k])
            mine_best[0] = structured  # every search starts from the structured starts
            end_of_share = used + share
            found = list(archive)
            # half of the share on COARSE segments from the best structured start with wide
            # steps, a quarter refining the best at full resolution, the rest shared by
            # `restarts` random coarse starts
            stages: list = [(down(min(archive, key=lambda fx: fx[0])[1]), 1.5, True,
                             share // 2 if restarts or segments > coarse else share)]
            if segments > coarse:
                stages.append((None, 0.5, False, share // 4 if restarts else share - share // 2))
            for _ in range(restarts):
                x0 = np.empty(2 * coarse)
                x0[0::2] = rng.uniform(0.5, 1.0, coarse)
                x0[1::2] = rng.uniform(-math.pi, math.pi) + rng.normal(0.0, 0.3, coarse)
                stages.append((x0, 1.5, True, max(4, (share - sum(st[3] for st in stages)) // restarts)))
            for x0, sigma, on_coarse, budget in stages:
                if x0 is None:  # refine the search's best so far at full resolution
                    x0 = min(found, key=lambda fx: fx[0])[1]
                cma_stage(rng, x0, sigma, min(budget, end_of_share - used), on_coarse, found)
            by_search.append(mine_best[0])
            tick()
    finally:
        limits.close()
        if bar is not None:
            bar.close()
    plan = plan_of(best["x"])
    sims = [outcome(plan, h) for h in steps]
    got = [distance(sm) for sm in sims]
    gains = [sign * (baseline[k] - got[k]) for k in range(len(steps))]
    gain = max(0.0, min(gains))
    if gain <= GAIN_ROUNDING * (1.0 + max(baseline)):
        gain = 0.0  # no improvement beyond rounding
    per_search = tuple(max(0.0, -f) if -f > GAIN_ROUNDING * (1.0 + max(baseline)) else 0.0 for f in by_search)
    settings = dict(sim_kw(dt), segments=segments, seed=seed, refine=refine, searches=n_searches,
                    opponent=str(opponent))
    return BestResponse(role=role, baseline=baseline[0], best=got[0], gain=gain, plan=plan,
                        baseline_simulation=bases[0], simulation=sims[0], evaluations=used, settings=settings,
                        baseline_fine=baseline[-1], best_fine=got[-1], searches=per_search,
                        spread=(max(per_search) - min(per_search)) if per_search else 0.0, transfers=transfers,
                        fine_simulation=sims[-1])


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
