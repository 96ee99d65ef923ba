//! Solving one game state (docs/theory: Feasible terminal points): who wins, the terminal point, the value, the
//! strategy kind, both headings and thrusts, the paper's index pair, the Theorem 4
//! Hamiltonian check and the certificate.
//!
//! The terminal point is the feasible terminal point nearest to the target. Feasible
//! points lie on curves traced in closed form, each with an exact test of what the point
//! contributes ([`Kind`]):
//! * L (isochrone intersections with full thrust, both branches): a point with
//!   `tA_j = tD_k` bounds the ADR against the capture region when ordering that one pair
//!   both ways changes the ADR predicate from the roots, and belongs to the closure of
//!   R_III when either ordering is R_III;
//! * the defender's B_II (`tD2 = tD3`): a point of the closure of R_III when the R_III
//!   conditions hold in the limit from inside M_D;
//! * the curve where `T*(u_hat)` jumps (see [`TangencyProfile`]): the intersections of the
//!   attacker's isochrones with thrust `g_m` and the defender's, for `tD2` on the flat part
//!   `[tau_m, tau_r]` of `G`; a point of the closure of R_III when the other conditions hold.
//!
//! Each curve is sampled; the intervals between samples are examined in the order of a
//! lower bound of their distance to the target, the test evaluated at their ends (so the
//! roots are computed only where the answer can lie). A feasible interval gives its
//! refined minimum of the distance (Brent); one where the test changes gives the refined
//! end of the feasible part (bisection on the test until the points are within 1e-11 of
//! the length scale: the corners where another boundary curve meets this one) and the
//! minimum over that part. The nearest candidate is the terminal point; others within
//! 1e-6 (relative) are reported as alternatives (ties). With `safe`, only points reached
//! along certified-safe paths count (docs/theory: The safe value).
//!
//! Its parts: `status` (the test at a point), `search` (the curves, their event zones
//! and feasible runs, the candidates) and `certificate` (run ends, Normal paths, the
//! Theorem 4 check); this module holds the solver's types and its answers.

use rayon::prelude::*;

use crate::codes::coded_enum;
use crate::error::{CoreError, Stop};
use crate::events::{Family, Pair as Players, Role, Shape, Tracer, Zones};
use crate::kinematics::{phi, Player, Vec2};
use crate::regions::{Classifier, Hints, Label};
use crate::roots::Roots;
use crate::tangency::{GameState, Tangency, TangencyProfile};

mod certificate;
mod search;
mod status;

coded_enum! {
    /// Who wins a game state (`Solution.winner`; the `outcome` arrays of batch solves).
    #[derive(Default)]
    pub enum Winner {
        /// the defender captures the attacker (or keeps it farthest from the target)
        #[default]
        Defender = 0 => "defender",
        /// the attacker reaches the target
        Attacker = 1 => "attacker",
    }
}

coded_enum! {
    /// The kind of the optimal strategy (docs/theory: Feasible terminal points).
    #[derive(Default)]
    pub enum Strategy {
        /// the attacker wins: Normal paths to the target
        #[default]
        Target = 0 => "target",
        /// the terminal point bounds the ADR (full thrust for both)
        Adr = 1 => "ADR",
        /// the terminal point is in the closure of R_III (the attacker's thrust `u_hat`)
        Mrr = 2 => "MRR",
    }
}

coded_enum! {
    /// The caveats of the certificate (docs/theory: The certificate and its caveats). The
    /// code of a caveat is its bit index in a [`Caveats`] mask.
    pub enum Caveat {
        MixedIndexPair = 0 => "mixed_index_pair",
        TerminalPointInRII = 1 => "terminal_point_in_r_ii",
        TargetInRII = 2 => "target_in_r_ii",
        Tie = 3 => "tie",
        NearTStarJump = 4 => "near_t_star_jump",
        UnresolvedEvent = 5 => "unresolved_event",
    }
}

/// A set of [`Caveat`]s as a bit mask (bit `c.code()` for caveat c); certified when empty.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Caveats(u8);

// every caveat has its bit in the u8 mask
const _: () = assert!(Caveat::ALL.len() <= u8::BITS as usize);

impl Caveats {
    /// No caveat.
    pub const NONE: Caveats = Caveats(0);

    /// The set holding just `c`.
    pub const fn of(c: Caveat) -> Caveats {
        Caveats(1 << c.code())
    }

    /// The set holding `c` when `flag`, else empty.
    pub const fn when(flag: bool, c: Caveat) -> Caveats {
        if flag {
            Caveats::of(c)
        } else {
            Caveats::NONE
        }
    }

    pub fn insert(&mut self, c: Caveat) {
        self.0 |= 1 << c.code();
    }

    pub const fn contains(self, c: Caveat) -> bool {
        self.0 >> c.code() & 1 == 1
    }

    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The mask as stored in the `caveats` arrays.
    pub const fn bits(self) -> u8 {
        self.0
    }

    /// The caveats in the set, in code order.
    pub fn iter(self) -> impl Iterator<Item = Caveat> {
        Caveat::ALL.into_iter().filter(move |&c| self.contains(c))
    }
}

impl std::ops::BitOr for Caveats {
    type Output = Caveats;
    fn bitor(self, o: Caveats) -> Caveats {
        Caveats(self.0 | o.0)
    }
}

/// Samples per piece of each traced curve: they seed the search (the order in which the
/// intervals between them are examined), every interval is searched for events.
const L_SAMPLES: usize = 48;
const B_SAMPLES: usize = 32;
const JUMP_SAMPLES: usize = 32;
/// Geometric seeds (ratio 4) added towards each end of a curve piece.
const END_SEEDS: usize = 10;
/// Resolution of an event zone: relative in t, and relative to the length scale in
/// the width of the points' enclosure (as fine as the corners' bisection).
const ZONE_T_RES: f64 = 1e-12;
const ZONE_X_RES: f64 = 1e-11;
/// A zone the budget leaves unresolved decides the value to the width of its points'
/// enclosure: up to this (relative to the length scale) it counts as resolved.
const ZONE_V_RES: f64 = 1e-8;
/// Boxes one event search may examine before it reports the rest unresolved.
const ZONE_BUDGET: usize = 1_000;
/// Offsets (relative to the local length scale) at which R_I labels are looked for.
const PROBE: f64 = 1e-7;
const PROBE_DIRECTIONS: usize = 8;
/// Relative gap within which another terminal point counts as a tie (docs/theory: Feasible terminal points).
pub const TIE_TOLERANCE: f64 = 1e-6;
/// Relative size of the Theorem 4 residual that counts as zero (rounding).
const HAMILTONIAN_TOLERANCE: f64 = 1e-9;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Solution {
    pub winner: Winner,
    pub strategy: Strategy,
    pub terminal_point: Vec2,
    pub value: f64,
    pub terminal_time: f64,
    pub attacker_heading: Vec2,
    pub defender_heading: Vec2,
    /// The thrusts the players play (the attacker's is `u_hat` on an MRR answer).
    pub attacker_thrust: f64,
    pub defender_thrust: f64,
    /// The paper's (j, k) at the terminal point (attacker's, defender's root index).
    pub index_pair: (u8, u8),
    pub in_r_ii: bool,
    pub hamiltonian: f64,
    /// The caveats of the certificate; certified when empty.
    pub caveats: Caveats,
    /// Number of other terminal points within [`TIE_TOLERANCE`] of the value.
    pub alternatives: u8,
    /// Computed as the attacker's safe value (docs/theory: The safe value).
    pub safe: bool,
}

impl Solution {
    /// Whether the paper's theory vouches for this solution (no caveat).
    pub fn certified(&self) -> bool {
        self.caveats.is_empty()
    }
}

/// Another terminal point tied with the reported one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Alternative {
    pub terminal_point: Vec2,
    pub value: f64,
    pub terminal_time: f64,
    pub index_pair: (u8, u8),
    pub strategy: Strategy,
}

/// What a point of a traced curve contributes to the feasible terminal points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    None,
    /// bounds the ADR against the capture region (ADR strategy)
    Adr,
    /// in the closure of R_III (MRR strategy)
    Mrr,
}

/// The traced curves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Curve {
    /// L with full thrust, branch 0 or 1
    L(usize),
    /// the defender's B_II, branch sign +1 / -1
    DefenderBii(f64),
    /// where `T*(u_hat)` jumps: L with the attacker's thrust `g_m`, branch 0 or 1
    Jump(usize),
}

impl Curve {
    /// The curve's name in `feasible_runs`: "L0", "L1" (L's branches), "B_II+", "B_II-"
    /// (the defender's B_II), "jump0", "jump1" (where `T*(u_hat)` jumps).
    pub fn name(&self) -> &'static str {
        match *self {
            Curve::L(0) => "L0",
            Curve::L(_) => "L1",
            Curve::DefenderBii(s) if s > 0.0 => "B_II+",
            Curve::DefenderBii(_) => "B_II-",
            Curve::Jump(0) => "jump0",
            Curve::Jump(_) => "jump1",
        }
    }
}

impl Kind {
    /// The kind's name: the strategy it gives ("ADR", "MRR"), "none" where infeasible.
    pub fn name(&self) -> &'static str {
        match self {
            Kind::None => "none",
            Kind::Adr => Strategy::Adr.name(),
            Kind::Mrr => Strategy::Mrr.name(),
        }
    }
}

/// What the attacker reaches and in which order, on one side of a crossing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Adr,
    RThree,
    Capture,
}

/// One pair of roots `(attacker slot j, defender slot k)` that coincide at a point of L,
/// and which of the two comes first on the side considered.
#[derive(Clone, Copy, Debug)]
struct Pair {
    j: usize,
    k: usize,
    attacker_first: bool,
}

/// The test of one curve point: what it contributes and the paper's index pair there.
#[derive(Clone, Copy, Debug)]
struct Status {
    kind: Kind,
    index_pair: (u8, u8),
    /// On L: the side where the attacker's root of the pair comes first is the ADR side.
    adr_attacker_first: bool,
}

const NO: Status = Status {
    kind: Kind::None,
    index_pair: (0, 0),
    adr_attacker_first: false,
};

/// One traced curve piece: its samples, their distances to the target and (lazily) the
/// test at each sample.
struct Track {
    curve: Curve,
    ts: Vec<f64>,
    hints: Hints,
}

/// An interval `(lower bound, track, sample)` ordered for a min-heap on the bound (ties
/// by track and sample, so the order is total and deterministic).
struct Bound((f64, usize, usize));

impl PartialEq for Bound {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == std::cmp::Ordering::Equal
    }
}
impl Eq for Bound {}
impl PartialOrd for Bound {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Bound {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        let (a, b) = (self.0, o.0);
        b.0.total_cmp(&a.0).then(b.1.cmp(&a.1)).then(b.2.cmp(&a.2))
    }
}

/// A terminal-point candidate on one of the traced curves.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    point: Vec2,
    time: f64,
    dist: f64,
    kind: Kind,
    curve: Curve,
    /// At a seed of the trace inside a run (not an event, not a piece end): the run goes on
    /// into the next interval, so this is no local minimum of its own and never a tie.
    seam: bool,
}

pub struct Solver {
    pub cl: Classifier,
    pub target: Vec2,
    pub include_r_iii: bool,
    /// The safe value (docs/theory: The safe value): only terminal points reached along certified-safe paths.
    pub safe: bool,
    /// Only what a strategy plays is needed (the closed-loop simulation): the nearest
    /// terminal point, its time, the thrusts and headings, the outcome. The certificate
    /// (caveats, index pair, `in_r_ii`, Theorem 4 residual) and the ties are then left
    /// out (zero, NaN); the terminal point, time and controls are exactly those of the
    /// full solve (see [`Solver::candidates`]).
    pub controls_only: bool,
    scale: f64,
    profile: TangencyProfile,
    pair: Players,
}

impl Solver {
    pub fn new(game: GameState, target: Vec2, include_r_iii: bool) -> Solver {
        let cl = Classifier::new(game);
        let a = &game.attacker;
        let d = &game.defender;
        let scale = 1.0_f64
            .max((a.position - target).norm())
            .max((d.position - target).norm())
            .max((a.position - d.position).norm());
        Solver {
            cl,
            target,
            include_r_iii,
            safe: false,
            controls_only: false,
            scale,
            profile: game.full_profile(),
            pair: Players {
                attacker: game.attacker,
                defender: game.defender,
                mu: game.mu,
            },
        }
    }

    /// The solver of the attacker's safe value (docs/theory: The safe value): the feasible terminal points
    /// restricted to those it reaches along a certified-safe path.
    pub fn new_safe(game: GameState, target: Vec2, include_r_iii: bool) -> Solver {
        Solver {
            safe: true,
            ..Solver::new(game, target, include_r_iii)
        }
    }

    /// The safe solver whose paths also keep `clearance` from the defender's disk until
    /// `window` before arrival (see [`Classifier::with_clearance`]): the closed-loop safe
    /// attacker's solver, so that a capture radius below `clearance` cannot catch it at a
    /// point where the safe path only touches the disk (the safe value is an infimum).
    pub fn new_safe_with_clearance(
        game: GameState,
        target: Vec2,
        include_r_iii: bool,
        clearance: f64,
        window: f64,
    ) -> Solver {
        let mut s = Solver::new_safe(game, target, include_r_iii);
        s.cl = Classifier::with_clearance(game, clearance, window);
        s
    }

    /// The attacker wins at the target: Normal paths to it.
    fn attacker_wins(&self, label: Label) -> Solution {
        let g = *self.game();
        let x = self.target;
        let mut h = Hints::default();
        let ta = self.cl.attacker.times(x, &mut h.attacker);
        let td = self.cl.defender.times(x, &mut h.defender);
        let (strategy, t, ua, j, in_r_ii) = match label {
            Label::RIII => {
                let t = td.t[1];
                let u = self.cl.u_hat(&x, t).unwrap_or(g.attacker.max_accel);
                let j = self.r3_with(&x, &ta, &td, None, false, None).unwrap_or(0);
                (Strategy::Mrr, t, u, j, false)
            }
            _ => {
                let (i, t) = self
                    .first_adr_root(&x, &ta, label == Label::RI)
                    .or_else(|| self.first_adr_root(&x, &ta, false))
                    .unwrap_or((0, ta.t[0]));
                (
                    if label == Label::RI {
                        Strategy::Target
                    } else {
                        Strategy::Adr
                    },
                    t,
                    g.attacker.max_accel,
                    ta.index(i),
                    label == Label::RII,
                )
            }
        };
        let (ea, _) = self.normal(&g.attacker, &x, t, ua);
        let tdf = td.t[0];
        let (ed, _) = self.normal(&g.defender, &x, tdf, g.defender.max_accel);
        // R_I is safe against any defender; elsewhere the answer rests on the theory
        let caveats = match label {
            Label::RI => Caveats::NONE,
            _ => {
                Caveats::when(label == Label::RII, Caveat::TargetInRII)
                    | Caveats::when(g.near_t_star_jump(&self.profile), Caveat::NearTStarJump)
            }
        };
        Solution {
            winner: Winner::Attacker,
            strategy,
            terminal_point: x,
            value: 0.0,
            terminal_time: t,
            attacker_heading: ea,
            defender_heading: ed,
            attacker_thrust: ua,
            defender_thrust: g.defender.max_accel,
            index_pair: (j, td.index(0)),
            in_r_ii,
            hamiltonian: f64::NAN,
            caveats,
            alternatives: 0,
            safe: false,
        }
    }

    /// Whether the attacker's MRR path to the target (in R_III) is certified safe.
    fn target_r_iii_safe(&self) -> bool {
        let x = self.target;
        let td = self.cl.defender.times(x, &mut Hints::default().defender);
        td.count == 3
            && self
                .cl
                .u_hat(&x, td.t[1])
                .is_some_and(|u| self.safe_path(&x, td.t[1], u))
    }

    /// The traced curve pieces (docs/theory: Feasible terminal points): L's two branches
    /// on each piece where the circles meet, the defender's B_II and the jump curve.
    fn tracks(&self) -> Vec<Track> {
        let g = *self.game();
        let mut tracks: Vec<Track> = Vec::with_capacity(10);
        // L lives where the circles meet: from the first external tangency to T*, except
        // between a second and a third external tangency (the circles part and meet
        // again). Each piece is traced on its own, so a short piece is never skipped.
        let ext = g.tangency_times(Tangency::External, g.attacker.max_accel);
        let ts = self.cl.t_star;
        let pieces: [(f64, f64); 2] = if ext.count == 3 {
            [(ext.t[0], ext.t[1].min(ts)), (ext.t[2], ts)]
        } else {
            [(ext.t[0], ts), (f64::NAN, f64::NAN)]
        };
        for (t0, t1) in pieces {
            for branch in 0..2 {
                self.track(Curve::L(branch), t0, t1, L_SAMPLES, &mut tracks);
            }
        }
        if self.include_r_iii && g.defender.velocity.norm() > 0.0 {
            let d = &self.cl.defender;
            let (tu, tsd) = (d.cusp_time(), d.barrier_time());
            for sign in [1.0, -1.0] {
                self.track(
                    Curve::DefenderBii(sign),
                    tu,
                    tsd.min(ts),
                    B_SAMPLES,
                    &mut tracks,
                );
            }
            if let Some((_, t0, t1)) = jump_curve_domain(&self.cl, &self.profile) {
                for branch in 0..2 {
                    self.track(Curve::Jump(branch), t0, t1, JUMP_SAMPLES, &mut tracks);
                }
            }
        }
        tracks
    }

    /// The feasible terminal-point candidates, nearest first: every candidate within the
    /// tie tolerance of the nearest one, and possibly others; and whether every event
    /// search met on the way was complete.
    ///
    /// Intervals between samples are examined in the order of a certified lower bound of
    /// the distance over them ([`Solver::ring_bound`], sharpened by the interval
    /// enclosure of the points when the interval comes up), and the search stops once the
    /// bound exceeds the nearest candidate found: the tests, which need the roots, are
    /// evaluated only where the answer can be, and no interval that could hold a nearer
    /// feasible point is left out.
    fn candidates(&self) -> (Vec<Candidate>, bool) {
        let mut tracks = self.tracks();
        let mut heap: std::collections::BinaryHeap<Bound> =
            std::collections::BinaryHeap::with_capacity(256);
        for (k, tr) in tracks.iter().enumerate() {
            for i in 0..tr.ts.len() - 1 {
                let lb = self.ring_bound(tr.curve, tr.ts[i], tr.ts[i + 1]);
                heap.push(Bound((lb, k, 2 * i)));
            }
        }
        let mut cands: Vec<Candidate> = Vec::with_capacity(16);
        let mut best = f64::INFINITY;
        let mut complete = true;
        let target = self.target;
        while let Some(Bound((lb, k, code))) = heap.pop() {
            // controls only: no ties are needed, and an interval whose bound exceeds the
            // nearest candidate found holds only farther ones (the bounds come in
            // ascending order and `best` only falls): the nearest candidate is the same
            let done = if self.controls_only {
                lb > best
            } else {
                lb > best + 2.0 * TIE_TOLERANCE * best
            };
            if done {
                break;
            }
            let i = code / 2;
            let tr = &mut tracks[k];
            if code % 2 == 0 {
                // sharpen the bound by the enclosure of the points, and come back to it
                let (t0, t1) = (tr.ts[i], tr.ts[i + 1]);
                let Some(bx) = self.pair.enclose(self.tracer(tr.curve).shape, t0, t1) else {
                    continue; // no point of the curve in this interval
                };
                let lb2 = bx.distance_lower(&target);
                if lb2 > lb {
                    heap.push(Bound((lb2, k, code + 1)));
                    continue;
                }
            }
            let n0 = cands.len();
            complete &= self.interval_candidates(tr, i, &mut cands);
            for c in &cands[n0..] {
                best = best.min(c.dist);
            }
        }
        cands.sort_by(|a, b| a.dist.total_cmp(&b.dist));
        (cands, complete)
    }

    /// The feasible runs of every traced curve piece, in the order of the pieces: `(curve,
    /// t0, t1, kind)`; runs that meet at a sample of the trace are joined. The second
    /// value says whether every event search was complete.
    pub fn feasible_runs(&self) -> (Vec<(Curve, f64, f64, Kind)>, bool) {
        let mut tracks = self.tracks();
        let mut out: Vec<(Curve, f64, f64, Kind)> = Vec::new();
        let mut complete = true;
        for tr in tracks.iter_mut() {
            let n0 = out.len();
            for i in 0..tr.ts.len() - 1 {
                let mut runs = Vec::new();
                complete &= self.runs(tr, i, &mut runs);
                for (a, b, kind) in runs {
                    match out[n0..].last_mut() {
                        Some(last) if last.3 == kind && last.2 == a => last.2 = b,
                        _ => out.push((tr.curve, a, b, kind)),
                    }
                }
            }
        }
        (out, complete)
    }

    pub fn solve(&self) -> Solution {
        self.solve_with_alternatives().0
    }

    /// The solution and the other terminal points tied with it (docs/theory: Feasible terminal points).
    pub fn solve_with_alternatives(&self) -> (Solution, Vec<Alternative>) {
        let label = self.label(&self.target);
        let wins = match label {
            Label::RI => true,
            Label::RII => !self.safe,
            Label::RIII if self.include_r_iii => !self.safe || self.target_r_iii_safe(),
            _ => false,
        };
        if wins {
            let mut s = self.attacker_wins(label);
            s.safe = self.safe;
            return (s, Vec::new());
        }
        let (cands, complete) = self.candidates();
        let Some(best) = cands.first().copied() else {
            return (self.degenerate(), Vec::new());
        };
        if self.controls_only {
            let mut sol = self.describe_controls(&best);
            sol.safe = self.safe;
            return (sol, Vec::new());
        }
        // ties: other local minima within the tolerance, at distinct points
        let sep = 1e-7 * (self.scale + best.point.norm());
        let mut alts: Vec<Candidate> = Vec::new();
        for c in &cands[1..] {
            if c.dist > best.dist + TIE_TOLERANCE * best.dist.max(f64::MIN_POSITIVE) {
                break;
            }
            if !c.seam
                && (c.point - best.point).norm() > sep
                && alts.iter().all(|a| (a.point - c.point).norm() > sep)
            {
                alts.push(*c);
            }
        }
        let mut sol = self.describe(&best);
        let alternatives: Vec<Alternative> = alts
            .iter()
            .map(|c| {
                let s = self.describe(c);
                Alternative {
                    terminal_point: s.terminal_point,
                    value: s.value,
                    terminal_time: s.terminal_time,
                    index_pair: s.index_pair,
                    strategy: s.strategy,
                }
            })
            .collect();
        sol.alternatives = alternatives.len().min(u8::MAX as usize) as u8;
        sol.safe = self.safe;
        if !alternatives.is_empty() {
            sol.caveats.insert(Caveat::Tie);
        }
        // a zone the budget left wide was searched by the test at its ends and bisection:
        // feasibility there is not proven (docs/theory: Events along the curves)
        if !complete {
            sol.caveats.insert(Caveat::UnresolvedEvent);
        }
        (sol, alternatives)
    }

    /// The defender-win solution with terminal point `c`, without the certificate (see
    /// [`Solver::controls_only`]): the same point, time, thrusts and headings as
    /// [`Solver::describe`].
    fn describe_controls(&self, c: &Candidate) -> Solution {
        let g = *self.game();
        let (x, t) = (c.point, c.time);
        let ud = g.defender.max_accel;
        let (strategy, ua) = match c.kind {
            Kind::Adr => (Strategy::Adr, g.attacker.max_accel),
            _ => (Strategy::Mrr, self.mrr_thrust(c.curve, &x, t)),
        };
        let (ea, _) = self.normal(&g.attacker, &x, t, ua);
        let (ed, _) = self.normal(&g.defender, &x, t, ud);
        Solution {
            winner: Winner::Defender,
            strategy,
            terminal_point: x,
            value: c.dist,
            terminal_time: t,
            attacker_heading: ea,
            defender_heading: ed,
            attacker_thrust: ua,
            defender_thrust: ud,
            hamiltonian: f64::NAN,
            ..Solution::default()
        }
    }

    /// The defender-win solution with terminal point `c`: [`Solver::describe_controls`]
    /// with the certificate (index pair, R_II test, Theorem 4 Hamiltonian, caveats).
    fn describe(&self, c: &Candidate) -> Solution {
        let g = *self.game();
        let base = self.describe_controls(c);
        let (x, t) = (c.point, c.time);
        let st = self.status(c.curve, t, &mut Hints::default());
        let in_r_ii = c.kind == Kind::Adr && !self.r_i_nearby(&x, t, st.adr_attacker_first);
        let (ham, ham_scale) = self.hamiltonian(&x, t, g.attacker.max_accel);
        let (j, k) = st.index_pair;
        let entering = |i: u8| i != 2;
        let mut caveats = Caveats::NONE;
        if !(ham.abs() <= HAMILTONIAN_TOLERANCE * ham_scale.max(f64::MIN_POSITIVE))
            || entering(j) != entering(k)
        {
            caveats.insert(Caveat::MixedIndexPair);
        }
        if in_r_ii {
            caveats.insert(Caveat::TerminalPointInRII);
        }
        if g.near_t_star_jump(&self.profile) {
            caveats.insert(Caveat::NearTStarJump);
        }
        Solution {
            index_pair: (j, k),
            in_r_ii,
            hamiltonian: ham,
            caveats,
            alternatives: 0,
            safe: false,
            ..base
        }
    }

    /// No feasible terminal point at all (e.g. coincident players): capture at once where
    /// they are.
    fn degenerate(&self) -> Solution {
        let g = self.game();
        let x = g.attacker.position;
        Solution {
            winner: Winner::Defender,
            strategy: Strategy::Adr,
            terminal_point: x,
            value: (x - self.target).norm(),
            terminal_time: 0.0,
            attacker_heading: Vec2::new(1.0, 0.0),
            defender_heading: Vec2::new(1.0, 0.0),
            attacker_thrust: g.attacker.max_accel,
            defender_thrust: g.defender.max_accel,
            index_pair: (0, 0),
            in_r_ii: false,
            hamiltonian: f64::NAN,
            caveats: Caveats::of(Caveat::MixedIndexPair),
            alternatives: 0,
            safe: false,
        }
    }
}

/// Curve (d) of the closure of R_III (docs/theory: Dominance regions), where `T*(u_hat)`
/// jumps: the intersections of the attacker's isochrone at the flat thrust `g_m` of the
/// tangency profile with the defender's full-thrust isochrone. Returns `(g_m, t0, t1)`:
/// the times on which the curve can bound R_III, `[tau_m, min(tau_r, T*, t_sD)]` (tD2 on
/// the flat part of the profile, before `T*`, where `u_hat <= u_A`, and before the
/// defender's barrier time, in its MRR); None where it cannot: no bump of the profile,
/// `g_m` outside `(0, u_A)` (no admissible thrust at which `T*` jumps) or an empty
/// interval. The one construction of the solver and of `_core.jump_curve`.
pub fn jump_curve_domain(cl: &Classifier, profile: &TangencyProfile) -> Option<(f64, f64, f64)> {
    let b = profile.bump?;
    let g = &cl.game;
    let gm = b.g_m(g.defender.max_accel);
    let t1 = b.tau_r.min(cl.t_star).min(cl.defender.barrier_time());
    (gm > 0.0 && gm < g.attacker.max_accel && t1 > b.tau_m).then_some((gm, b.tau_m, t1))
}

/// Solves one state.
pub fn solve(game: GameState, target: Vec2, include_r_iii: bool) -> Solution {
    Solver::new(game, target, include_r_iii).solve()
}

/// Solves many states `(xA, yA, vxA, vyA, xD, yD, vxD, vyD)` (flat, 8 per row) in
/// parallel; each row exactly as [`solve`] would. Stops with [`CoreError::Interrupted`]
/// at the next state once `stop` is requested.
#[allow(clippy::too_many_arguments)]
pub fn solve_many(
    states: &[f64],
    ua: f64,
    ud: f64,
    mu: f64,
    target: Vec2,
    include_r_iii: bool,
    out: &mut [Solution],
    stop: &Stop,
) -> Result<(), CoreError> {
    per_row(states, ua, ud, mu, out, stop, |g| {
        solve(g, target, include_r_iii)
    })
}

/// `f` of the game state of every batch row (see [`state_row`]) into `out`, in parallel;
/// stops with [`CoreError::Interrupted`] at the next row once `stop` is requested. The
/// loop of the batch entry points ([`solve_many`], the Isaacs residual's).
pub fn per_row<T: Send>(
    states: &[f64],
    ua: f64,
    ud: f64,
    mu: f64,
    out: &mut [T],
    stop: &Stop,
    f: impl Fn(GameState) -> T + Sync,
) -> Result<(), CoreError> {
    out.par_iter_mut().enumerate().try_for_each(|(i, o)| {
        stop.check()?;
        *o = f(state_row(&states[8 * i..8 * i + 8], ua, ud, mu));
        Ok(())
    })
}

/// The game state of one batch row `(xA, yA, vxA, vyA, xD, yD, vxD, vyD)` with the given
/// thrust bounds and damping.
pub fn state_row(s: &[f64], ua: f64, ud: f64, mu: f64) -> GameState {
    GameState {
        attacker: Player::new([s[0], s[1]], [s[2], s[3]], ua),
        defender: Player::new([s[4], s[5]], [s[6], s[7]], ud),
        mu,
    }
}

/// Solves every attacker-defender pair of a team game (docs/theory: Teams): `attackers` and
/// `defenders` flat, `(x, y, vx, vy, max_accel)` per player; `out[i * M + j]` is the game
/// of attacker i against defender j, exactly as [`solve`] would give it. Stops with
/// [`CoreError::Interrupted`] at the next pair once `stop` is requested.
pub fn solve_pairs(
    attackers: &[f64],
    defenders: &[f64],
    mu: f64,
    target: Vec2,
    include_r_iii: bool,
    out: &mut [Solution],
    stop: &Stop,
) -> Result<(), CoreError> {
    let m = defenders.len() / 5;
    out.par_iter_mut().enumerate().try_for_each(|(k, o)| {
        stop.check()?;
        let (a, d) = (
            &attackers[5 * (k / m)..5 * (k / m) + 5],
            &defenders[5 * (k % m)..5 * (k % m) + 5],
        );
        let game = GameState {
            attacker: Player::new([a[0], a[1]], [a[2], a[3]], a[4]),
            defender: Player::new([d[0], d[1]], [d[2], d[3]], d[4]),
            mu,
        };
        *o = solve(game, target, include_r_iii);
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(n: u8) -> GameState {
        let (xa, va, xd, vd) = match n {
            1 => ([1.0, -0.1], [0.0, 0.0], [1.2, 0.1], [-0.5, -1.0]),
            2 => (
                [-0.3457, 0.0517],
                [0.0862, 0.0338],
                [-0.6728, -0.0455],
                [1.6534, 0.0907],
            ),
            _ => ([0.0, -5.0], [0.0, 0.0], [-0.5, -4.9], [2.0, 0.0]),
        };
        GameState {
            attacker: Player::new(xa, va, 1.0),
            defender: Player::new(xd, vd, 2.0),
            mu: 1.0,
        }
    }

    use crate::testing::uniform;

    #[test]
    fn caveat_sets_are_bit_masks_of_the_codes() {
        let mut c = Caveats::NONE;
        assert!(c.is_empty() && c.bits() == 0);
        c.insert(Caveat::Tie);
        c.insert(Caveat::MixedIndexPair);
        c.insert(Caveat::Tie);
        assert_eq!(c.bits(), 0b01001);
        assert!(c.contains(Caveat::Tie) && !c.contains(Caveat::TargetInRII));
        assert_eq!(
            c.iter().collect::<Vec<_>>(),
            [Caveat::MixedIndexPair, Caveat::Tie]
        );
        assert_eq!(Caveats::when(false, Caveat::Tie), Caveats::NONE);
        let two = Caveats::when(true, Caveat::NearTStarJump) | Caveats::of(Caveat::TargetInRII);
        assert_eq!(two.bits(), 0b10100);
        assert_eq!(Caveat::NAMES[4], "near_t_star_jump");
    }

    #[test]
    fn simple_zones_hold_one_change_of_the_test_at_most() {
        // a simple zone is decided by its ends because it holds one event at most: the
        // test, sampled densely across every simple zone of random states, changes once
        // at most there
        let mut rnd = uniform(4242);
        let (mut zones, mut changed) = (0usize, 0usize);
        for _ in 0..60 {
            let (attacker, defender) = random_players(&mut rnd);
            let g = GameState {
                attacker,
                defender,
                mu: [0.0, 0.5, 1.0, 2.0][(rnd(0.0, 4.0) as usize).min(3)],
            };
            let sv = Solver::new(g, Vec2::new(rnd(-0.5, 0.5), rnd(-0.5, 0.5)), false);
            for mut tr in sv.tracks() {
                if !matches!(tr.curve, Curve::L(_)) {
                    continue;
                }
                for i in 0..tr.ts.len() - 1 {
                    let z = sv.tracer(tr.curve).zones(tr.ts[i], tr.ts[i + 1]);
                    for (k, &(z0, z1)) in z.zones.iter().enumerate() {
                        if !z.simple[k] || zones >= 400 {
                            continue;
                        }
                        zones += 1;
                        let n = 60;
                        let kinds: Vec<Kind> = (0..=n)
                            .map(|j| {
                                let t = z0 + (z1 - z0) * j as f64 / n as f64;
                                sv.status(tr.curve, t, &mut tr.hints).kind
                            })
                            .collect();
                        let changes = kinds.windows(2).filter(|w| w[0] != w[1]).count();
                        assert!(changes <= 1, "{g:?} zone ({z0}, {z1}): {kinds:?}");
                        changed += changes;
                    }
                }
            }
        }
        assert!(zones >= 50, "only {zones} simple zones");
        assert!(changed > 0, "no simple zone held a change");
    }

    /// The players of a random test state: positions in [-2, 2]^2, velocities in
    /// [-1.5, 1.5]^2, thrust bounds 1 and 2 (drawn in that order).
    fn random_players(rnd: &mut impl FnMut(f64, f64) -> f64) -> (Player, Player) {
        let mut player = |u| {
            let x = [rnd(-2.0, 2.0), rnd(-2.0, 2.0)];
            Player::new(x, [rnd(-1.5, 1.5), rnd(-1.5, 1.5)], u)
        };
        let a = player(1.0);
        (a, player(2.0))
    }

    #[test]
    fn case1_open_loop_value() {
        let s = solve(case(1), Vec2::zeros(), true);
        assert_eq!(s.winner, Winner::Defender);
        assert_eq!(s.strategy, Strategy::Adr);
        assert!((s.value - 0.7789).abs() < 1e-4, "{}", s.value);
        assert!(s.hamiltonian.abs() < 1e-9, "{}", s.hamiltonian);
    }

    #[test]
    fn paper_cases_2_and_3_as_the_paper_describes_them() {
        // case 2 (the paper's second experiment): the real minimum lies in R_III, so the
        // answer is MRR, and it is better for the attacker than ignoring R_III (the ADR
        // answer); the MRR terminal point pairs an arriving root with a leaving one
        let mrr = solve(case(2), Vec2::zeros(), true);
        let adr = solve(case(2), Vec2::zeros(), false);
        assert_eq!(mrr.winner, Winner::Defender);
        assert_eq!((mrr.strategy, adr.strategy), (Strategy::Mrr, Strategy::Adr));
        assert!(mrr.value < adr.value, "{} !< {}", mrr.value, adr.value);
        assert!(mrr.attacker_thrust < 1.0, "{}", mrr.attacker_thrust);
        assert!(mrr.caveats.contains(Caveat::MixedIndexPair));
        // case 3 (the third experiment): the attacker's ADR terminal point lies in R_II
        let s = solve(case(3), Vec2::zeros(), true);
        assert_eq!((s.winner, s.strategy), (Winner::Defender, Strategy::Adr));
        assert!(s.in_r_ii && s.caveats.contains(Caveat::TerminalPointInRII));
        assert!(s.value > 1.0 && s.value.is_finite(), "{}", s.value);
    }

    #[test]
    fn controls_only_plays_exactly_the_full_solve() {
        // random states (ties and R_III among them), plain and safe, with and without
        // R_III: the same terminal point, time, thrusts, headings and outcome, bitwise
        let mut rnd = uniform(987654321);
        let mut states: Vec<(GameState, Vec2)> =
            (1..=3).map(|n| (case(n), Vec2::zeros())).collect();
        for i in 0..120 {
            let (attacker, defender) = random_players(&mut rnd);
            let g = GameState {
                attacker,
                defender,
                mu: [0.0, 0.3, 1.0, 3.0][i % 4],
            };
            states.push((g, Vec2::new(rnd(-1.0, 1.0), rnd(-1.0, 1.0))));
        }
        let (mut defender_wins, mut ties) = (0, 0);
        for (g, target) in states {
            for include_r_iii in [true, false] {
                for safe in [false, true] {
                    let full = if safe {
                        Solver::new_safe(g, target, include_r_iii)
                    } else {
                        Solver::new(g, target, include_r_iii)
                    };
                    let mut fast = if safe {
                        Solver::new_safe(g, target, include_r_iii)
                    } else {
                        Solver::new(g, target, include_r_iii)
                    };
                    fast.controls_only = true;
                    let (a, b) = (full.solve(), fast.solve());
                    let key = |s: &Solution| {
                        [
                            s.terminal_point.x,
                            s.terminal_point.y,
                            s.terminal_time,
                            s.value,
                            s.attacker_thrust,
                            s.defender_thrust,
                            s.attacker_heading.x,
                            s.attacker_heading.y,
                            s.defender_heading.x,
                            s.defender_heading.y,
                        ]
                        .map(f64::to_bits)
                    };
                    assert_eq!(key(&a), key(&b), "{g:?} {target:?} {a:?} {b:?}");
                    assert_eq!(
                        (a.winner, a.strategy, a.safe),
                        (b.winner, b.strategy, b.safe)
                    );
                    defender_wins += usize::from(a.winner == Winner::Defender);
                    ties += usize::from(a.alternatives > 0);
                }
            }
        }
        // ties are rare since the candidates at seeds inside a run no longer count as
        // local minima of their own (most ties reported before were such seams)
        assert!(defender_wins > 300, "{defender_wins} {ties}");
    }
}
