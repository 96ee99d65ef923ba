//! Closed-loop simulation: the zero-order-hold step, the in-step event search and the
//! named strategies (the paper's section "Simulations"; the simulation page of the docs).
//!
//! Every step each player's strategy maps the current state to a control (thrust times a
//! unit heading), held constant over the step. Under constant controls the step is exact
//! (see [`crate::kinematics`]), and so is the relative position of two points moving with
//! constant controls:
//!
//! ```text
//! r(tau) = a + b phi1(tau) + c phi2(tau),   r'(tau) = b e^{-mu tau} + c phi1(tau),
//! r''(tau) = e^{-mu tau} (c - mu b)
//! ```
//!
//! The second derivative has a fixed direction and a decreasing length, which gives the
//! certified event search of [`first_event`]: the first `tau` in `[0, h]` with `|r| <= R`.

use crate::codes::coded_enum;
use crate::error::{check_nonnegative, check_range, num, CoreError, ErrorKind, Stop};
use crate::kinematics::{phi, Player, Vec2};
use crate::solve::{Solution, Solver, Winner};
use crate::tangency::{GameState, Tangency};

coded_enum! {
    /// How a simulated game ended (`SimulationResult.ending`).
    #[derive(Default)]
    pub enum Ending {
        /// the players came within the capture radius
        Capture = 0 => "capture",
        /// the attacker came within the target radius first
        TargetReached = 1 => "target_reached",
        /// neither before the horizon
        #[default]
        Timeout = 2 => "timeout",
    }
}

/// Most steps one simulation may take.
pub const MAX_STEPS: f64 = 5e7;

/// Relative rounding slack of the event search's bounds (the computed `r` and `r'` carry
/// a few ulp of the size of their terms).
const EVENT_SLACK: f64 = 1e-14;

/// The first `tau` in `[0, h]` at which `|a + b phi1(tau) + c phi2(tau)| <= radius`, or
/// `None` when there is none.
///
/// Certified by interval bounds, not by sampling. On a piece `[lo, lo + s]`, with `r0`,
/// `v0` the value and derivative at `lo` and `W = |c - mu b| e^{-mu lo}` the bound of
/// `|r''|` there:
/// * `|r(lo + sigma)| >= |r0 + v0 sigma| - W s^2 / 2`: when the minimum over the segment
///   minus that bound exceeds the radius, the piece holds no event;
/// * `(r . r')' = |r'|^2 + r . r''` lies in `[-Rm W, Vm^2 + Rm W]` with `Rm = |r0| + |v0| s
///   + W s^2 / 2` and `Vm = |v0| + W s`, so `q = |r|^2 - radius^2` is monotone on the piece
///   when `r0 . v0` plus the upper (lower) bound times `s` stays below (above) zero.
///
/// Pieces are examined left to right, split in halves until one of the two certificates
/// holds; `q > 0` holds at the left end of every piece examined (it held on everything
/// before), so a decreasing piece with `q(hi) <= 0` holds exactly one crossing, found by
/// bisection to the rounding width (the returned time has `q <= 0`). A piece over which
/// `|r|` varies by less than the rounding slack is not split further: it counts as its
/// right end (so a graze, or a pass through a zero radius, whose depth is below rounding
/// is decided by the sign of `q` there, and the search never splits rounding noise).
pub fn first_event(a: Vec2, b: Vec2, c: Vec2, radius: f64, mu: f64, h: f64) -> Option<f64> {
    let r2 = radius * radius;
    let q = |tau: f64| -> f64 {
        let p = phi(mu, tau);
        (a + b * p.phi1 + c * p.phi2).norm_squared() - r2
    };
    if a.norm_squared() <= r2 {
        return Some(0.0);
    }
    if !(h > 0.0) {
        return None;
    }
    let w = (c - b * mu).norm();
    let ph = phi(mu, h);
    let scale = a.norm() + b.norm() * ph.phi1 + c.norm() * ph.phi2 + radius;
    let slack = EVENT_SLACK * scale;
    // the pieces still to examine, the leftmost last; most searches end on the whole
    // step (no event near), so the stack is allocated only when a piece is split
    let mut stack: Vec<(f64, f64)> = Vec::new();
    let mut next = Some((0.0, h));
    while let Some((lo, hi)) = next.take().or_else(|| stack.pop()) {
        let p = phi(mu, lo);
        let r0 = a + b * p.phi1 + c * p.phi2;
        let v0 = b * p.decay + c * p.phi1;
        let s = hi - lo;
        let ww = w * p.decay;
        let curve = 0.5 * ww * s * s;
        let vv = v0.norm_squared();
        let sigma = if vv > 0.0 {
            (-r0.dot(&v0) / vv).clamp(0.0, s)
        } else {
            0.0
        };
        let closest = (r0 + v0 * sigma).norm();
        if closest - curve - slack > radius {
            continue; // no event on the piece
        }
        if v0.norm() * s + curve <= slack {
            // |r| varies by less than the rounding slack over the piece: its sign
            // pattern inside is rounding noise; the piece counts as its right end
            if q(hi) <= 0.0 {
                return Some(hi);
            }
            continue;
        }
        let rm = r0.norm() + v0.norm() * s + curve;
        let vm = v0.norm() + ww * s;
        let d0 = r0.dot(&v0);
        let dslack = EVENT_SLACK * (scale * vm + rm * vm);
        if d0 + (vm * vm + rm * ww) * s < -dslack {
            // q decreasing on the piece: one crossing at most
            if q(hi) <= 0.0 {
                return Some(bisect_crossing(lo, hi, &q));
            }
            continue;
        }
        if d0 - rm * ww * s > dslack {
            continue; // q increasing from q(lo) > 0
        }
        let mid = 0.5 * (lo + hi);
        if !(mid > lo && mid < hi) {
            if q(hi) <= 0.0 {
                return Some(hi);
            }
            continue;
        }
        stack.push((mid, hi));
        next = Some((lo, mid));
    }
    None
}

/// The crossing of `q` on `[lo, hi]` (`q(lo) > 0 >= q(hi)`, one crossing), by bisection to
/// the rounding width; the returned time has `q <= 0`.
fn bisect_crossing(mut lo: f64, mut hi: f64, q: &impl Fn(f64) -> f64) -> f64 {
    loop {
        let mid = 0.5 * (lo + hi);
        if !(mid > lo && mid < hi) {
            return hi;
        }
        if q(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
}

coded_enum! {
    /// The named feedback strategies (see `dampedra.simulate`).
    pub enum Named {
        Optimal = 0 => "optimal",
        Adr = 1 => "adr",
        Safe = 2 => "safe",
        Intercept = 3 => "intercept",
        Robust = 4 => "robust",
        PurePursuit = 5 => "pure_pursuit",
        OptimalPursuit = 6 => "optimal_pursuit",
        SafePath = 7 => "safe_path",
    }
}

impl Named {
    /// Whether `role` may play it (`safe` is the attacker's, `intercept` and `robust` the
    /// defender's).
    pub fn allowed(self, role: Role) -> bool {
        match self {
            Named::Safe | Named::SafePath => role == Role::Attacker,
            Named::Intercept | Named::Robust => role == Role::Defender,
            _ => true,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Attacker,
    Defender,
}

/// One player's control source.
#[derive(Clone, Copy, Debug)]
pub enum Control<'a> {
    Named(Named),
    /// Open-loop plan: thrust and heading (radians) held over `thrust.len()` equal
    /// segments of `horizon`; the last segment's control is kept after the horizon.
    Plan {
        thrust: &'a [f64],
        heading: &'a [f64],
        horizon: f64,
    },
}

/// What a strategy sees: both players' current states and the game's constants.
#[derive(Clone, Copy, Debug)]
pub struct State {
    pub t: f64,
    pub game: GameState,
    pub target: Vec2,
}

/// The unit vector of `d`, or `fallback` when `d` is zero or not finite.
#[inline]
fn unit(d: Vec2, fallback: Vec2) -> Vec2 {
    let n = d.x.hypot(d.y);
    if n > 0.0 && n.is_finite() {
        d / n
    } else {
        fallback
    }
}

/// The closed-loop `safe` attacker keeps this many capture radii of clearance from the
/// defender's disk (see [`SolveCache::for_settings`]).
pub const SAFE_CLEARANCE_RADII: f64 = 2.0;
/// ... until this many steps (at least [`SAFE_WINDOW_MIN`] time units) before arrival.
pub const SAFE_WINDOW_STEPS: f64 = 5.0;
pub const SAFE_WINDOW_MIN: f64 = 0.05;

/// One solve per state, shared by both players' strategies.
#[derive(Default)]
pub struct SolveCache {
    key: Option<(bool, bool)>,
    solution: Solution,
    /// Clearance and window of the `safe` strategy's paths (0: the safe value itself).
    safe_clearance: f64,
    safe_window: f64,
    /// The control `safe_path` committed to, and the time of its planned arrival (kept by
    /// [`SolveCache::clear`]).
    committed: Option<(Vec2, f64)>,
}

impl SolveCache {
    /// The cache of a simulation with settings `st`. Its `safe` strategy solves with a
    /// clearance of [`SAFE_CLEARANCE_RADII`] capture radii until the last
    /// `max(SAFE_WINDOW_STEPS dt, SAFE_WINDOW_MIN)` of the path: the safe value is an
    /// infimum whose path, where the restriction binds, touches the defender's disk before
    /// arrival, and a defender heading for that point captures an attacker that rides it
    /// with any positive capture radius (docs/theory: The safe value).
    pub fn for_settings(st: &Settings) -> SolveCache {
        SolveCache {
            safe_clearance: SAFE_CLEARANCE_RADII * st.capture_radius,
            safe_window: (SAFE_WINDOW_STEPS * st.dt).max(SAFE_WINDOW_MIN),
            ..SolveCache::default()
        }
    }

    fn get(&mut self, s: &State, include_r_iii: bool, safe: bool) -> Solution {
        if self.key != Some((include_r_iii, safe)) {
            let mut solver = if safe && self.safe_clearance > 0.0 {
                Solver::new_safe_with_clearance(
                    s.game,
                    s.target,
                    include_r_iii,
                    self.safe_clearance,
                    self.safe_window,
                )
            } else if safe {
                Solver::new_safe(s.game, s.target, include_r_iii)
            } else {
                Solver::new(s.game, s.target, include_r_iii)
            };
            // the strategies play the controls and the planned terminal point only
            solver.controls_only = true;
            self.solution = solver.solve();
            self.key = Some((include_r_iii, safe));
        }
        self.solution
    }

    /// Forget the solution (the state changed); a `safe_path` commitment stays.
    pub fn clear(&mut self) {
        self.key = None;
    }

    /// The terminal point and terminal time (time to go) of the solution computed for
    /// this state, if any (the last one where the players solved with different flags).
    pub fn planned(&self) -> Option<[f64; 3]> {
        self.key.map(|_| {
            let s = &self.solution;
            [s.terminal_point.x, s.terminal_point.y, s.terminal_time]
        })
    }
}

/// The thrust vector `accel * heading / |heading|` (zero where the heading is zero).
#[inline]
fn thrust_vector(accel: f64, heading: Vec2) -> Vec2 {
    unit(heading, Vec2::zeros()) * accel
}

/// Full thrust toward the point where the isochrones first become internally tangent
/// (at `T*`): the touching point lies on the ray from `c_D` through `c_A`.
fn optimal_pursuit(s: &State, u_max: f64) -> Vec2 {
    let g = &s.game;
    let tt = g.tangency_times(Tangency::Internal, g.attacker.max_accel).t[0];
    let p1 = phi(g.mu, tt).phi1;
    let ca = g.attacker.position + g.attacker.velocity * p1;
    let cd = g.defender.position + g.defender.velocity * p1;
    let fallback = unit(
        g.attacker.position - g.defender.position,
        Vec2::new(1.0, 0.0),
    );
    thrust_vector(u_max, unit(ca - cd, fallback))
}

/// The first time in `(0, t_end)` at which the attacker's path under the constant thrust
/// vector `ua` is inside the defender's isochrone disk, or `None` (the `intercept`
/// strategy's prediction): samples of `|x_A - c_D| - u_D phi2` on 256 times denser near
/// 0, the first sign change refined by 60 bisections; the last 1 % of the plan is left
/// out (both arrive at the terminal point there anyway).
fn first_inside(s: &State, ua: Vec2, t_end: f64) -> Option<f64> {
    const N: usize = 256;
    let g = &s.game;
    let a = g.attacker.position - g.defender.position;
    let b = g.attacker.velocity - g.defender.velocity;
    let ud = g.defender.max_accel;
    let gap = |tau: f64| -> f64 {
        let p = phi(g.mu, tau);
        let r = a + b * p.phi1 + ua * p.phi2;
        r.x.hypot(r.y) - ud * p.phi2
    };
    let mut prev = 0.0;
    for k in 1..=N {
        let f = k as f64 / N as f64;
        let tk = t_end * (f * f);
        if !(tk < 0.99 * t_end) {
            break;
        }
        if gap(tk) <= 0.0 {
            let (mut lo, mut hi) = (prev, tk);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if gap(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(hi);
        }
        prev = tk;
    }
    None
}

/// The control (thrust vector) of a named strategy for `role` in state `s`.
pub fn named_control(name: Named, role: Role, s: &State, cache: &mut SolveCache) -> Vec2 {
    let g = &s.game;
    let (me, other) = match role {
        Role::Attacker => (&g.attacker, &g.defender),
        Role::Defender => (&g.defender, &g.attacker),
    };
    let from_solution = |sol: &Solution| match role {
        Role::Attacker => thrust_vector(sol.attacker_accel, sol.attacker_heading),
        Role::Defender => thrust_vector(sol.defender_accel, sol.defender_heading),
    };
    match name {
        Named::Optimal | Named::Adr | Named::Safe => {
            let sol = cache.get(s, name != Named::Adr, name == Named::Safe);
            from_solution(&sol)
        }
        Named::SafePath => {
            // the safe value's guarantee belongs to its open-loop path: solved once and
            // held (a Normal path has constant thrust and heading) until its planned
            // arrival, then solved again from the state there
            match cache.committed {
                Some((u, until)) if s.t < until => u,
                _ => {
                    let sol = cache.get(s, true, true);
                    let u = from_solution(&sol);
                    let tf = if sol.terminal_time > 0.0 {
                        sol.terminal_time
                    } else {
                        0.0
                    };
                    cache.committed = Some((u, s.t + tf));
                    u
                }
            }
        }
        Named::Robust => {
            let sol = cache.get(s, true, false);
            let tt = g.tangency_times(Tangency::Internal, g.attacker.max_accel);
            if sol.winner == Winner::Defender && tt.count == 3 && tt.t.iter().all(|t| t.is_finite())
            {
                // a brief internal tangency comes first: the attacker's disk lies inside
                // the defender's at T* and leaves it again; capture there instead of
                // heading for the far terminal point, which a jump of T* would take away
                optimal_pursuit(s, me.max_accel)
            } else {
                from_solution(&sol)
            }
        }
        Named::Intercept => {
            let sol = cache.get(s, true, false);
            let tf = sol.terminal_time;
            let ua = sol.attacker_heading * sol.attacker_accel;
            let hit = if tf > 0.0 {
                first_inside(s, ua, tf)
            } else {
                None
            };
            match hit {
                None => from_solution(&sol),
                Some(t_hit) => {
                    let p = phi(g.mu, t_hit);
                    let xa = g.attacker.position + g.attacker.velocity * p.phi1 + ua * p.phi2;
                    let cd = g.defender.position + g.defender.velocity * p.phi1;
                    thrust_vector(me.max_accel, unit(xa - cd, sol.defender_heading))
                }
            }
        }
        Named::PurePursuit => {
            let aim = match role {
                Role::Attacker => s.target - me.position,
                Role::Defender => other.position - me.position,
            };
            thrust_vector(me.max_accel, unit(aim, Vec2::new(1.0, 0.0)))
        }
        Named::OptimalPursuit => optimal_pursuit(s, me.max_accel),
    }
}

/// The control of `src` for `role` at state `s`.
pub fn control(src: &Control, role: Role, s: &State, cache: &mut SolveCache) -> Vec2 {
    match *src {
        Control::Named(n) => named_control(n, role, s, cache),
        Control::Plan {
            thrust,
            heading,
            horizon,
        } => {
            let n = thrust.len();
            let k = ((s.t / horizon * n as f64) as usize).min(n - 1);
            let (hs, hc) = heading[k].sin_cos();
            Vec2::new(hc, hs) * thrust[k]
        }
    }
}

/// Settings of one simulation.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    pub dt: f64,
    pub capture_radius: f64,
    pub target_radius: f64,
    pub t_max: f64,
}

/// `v` when finite and positive, else the error that names it.
fn positive(name: &str, v: f64) -> Result<f64, CoreError> {
    check_range(name, &[v])?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(CoreError::invalid(
            ErrorKind::OutOfRange,
            name,
            "> 0",
            num(v),
        ))
    }
}

/// Checks an open-loop plan (see [`Control::Plan`]): as many thrusts as headings, at
/// least one; a positive horizon; finite headings; thrusts in `[0, u_max]`.
pub fn check_plan(
    thrust: &[f64],
    heading: &[f64],
    horizon: f64,
    u_max: f64,
) -> Result<(), CoreError> {
    if thrust.is_empty() || thrust.len() != heading.len() {
        return Err(CoreError::invalid(
            ErrorKind::Shape,
            "plan",
            "as many thrusts as headings, at least one",
            format!("{} thrusts and {} headings", thrust.len(), heading.len()),
        ));
    }
    positive("plan.horizon", horizon)?;
    check_range("plan.heading", heading)?;
    check_range("plan.thrust", thrust)?;
    if let Some(u) = thrust.iter().find(|&&u| !(u >= 0.0 && u <= u_max)) {
        return Err(CoreError::invalid(
            ErrorKind::OutOfRange,
            "plan.thrust",
            format!("in [0, {}]", num(u_max)),
            num(*u),
        ));
    }
    Ok(())
}

/// The objective ([`objective`]) of every open-loop plan of `role` against the named
/// `opponent`, in parallel (the judge's search): `thrust` and `heading` hold one plan of
/// `k` segments per row (flat), each checked first ([`check_plan`]). Stops with
/// [`CoreError::Interrupted`] once `stop` is requested.
#[allow(clippy::too_many_arguments)]
pub fn simulate_plans(
    game: GameState,
    target: Vec2,
    role: Role,
    opponent: Named,
    thrust: &[f64],
    heading: &[f64],
    k: usize,
    horizon: f64,
    st: &Settings,
    stop: &Stop,
) -> Result<Vec<f64>, CoreError> {
    use rayon::prelude::*;
    let other = match role {
        Role::Attacker => Role::Defender,
        Role::Defender => Role::Attacker,
    };
    if !opponent.allowed(other) {
        return Err(CoreError::invalid(
            ErrorKind::OutOfRange,
            "opponent",
            "a strategy the other role may play",
            opponent.name(),
        ));
    }
    if k == 0 || thrust.len() != heading.len() || thrust.len() % k != 0 {
        return Err(CoreError::invalid(
            ErrorKind::Shape,
            "heading",
            "of the shape of thrust, (n, k) with k >= 1",
            format!("{} and {} entries, k = {k}", heading.len(), thrust.len()),
        ));
    }
    let u_max = match role {
        Role::Attacker => game.attacker.max_accel,
        Role::Defender => game.defender.max_accel,
    };
    for (a, b) in thrust.chunks(k).zip(heading.chunks(k)) {
        check_plan(a, b, horizon, u_max)?;
    }
    let opp = Control::Named(opponent);
    thrust
        .par_chunks(k)
        .zip(heading.par_chunks(k))
        .map(|(a, b)| {
            stop.check()?;
            let plan = Control::Plan {
                thrust: a,
                heading: b,
                horizon,
            };
            let tr = match role {
                Role::Attacker => simulate(game, target, &plan, &opp, st, false, stop),
                Role::Defender => simulate(game, target, &opp, &plan, st, false, stop),
            }?;
            Ok(objective(&tr))
        })
        .collect()
}

/// The clock and the ending at the start: one owner for every loop that plays a game
/// (the core's, the environments', and the Python loops of callables and teams, through
/// the binding).
impl Settings {
    /// The settings of a simulation, checked: `dt` and `t_max` finite and positive, the
    /// radii finite and non-negative, at most [`MAX_STEPS`] steps; the errors name the
    /// argument. The one check of every entry point that simulates.
    pub fn try_new(
        dt: f64,
        capture_radius: f64,
        target_radius: f64,
        t_max: f64,
    ) -> Result<Settings, CoreError> {
        let st = Settings {
            dt: positive("dt", dt)?,
            capture_radius: check_nonnegative("capture_radius", capture_radius)?,
            target_radius: check_nonnegative("target_radius", target_radius)?,
            t_max: positive("t_max", t_max)?,
        };
        if st.t_max / st.dt > MAX_STEPS {
            return Err(CoreError::invalid(
                ErrorKind::OutOfRange,
                "t_max / dt",
                format!("at most {MAX_STEPS:e} steps"),
                num(st.t_max / st.dt),
            ));
        }
        Ok(st)
    }

    /// Steps to the horizon: `ceil(t_max / dt)`, a step that would overshoot by less than
    /// 1e-9 of `dt` (rounding of the quotient) not counted.
    pub fn step_count(&self) -> usize {
        (self.t_max / self.dt - 1e-9).ceil() as usize
    }

    /// The length of the step from time `t`: `dt`, or what is left to the horizon.
    pub fn step_length(&self, t: f64) -> f64 {
        self.dt.min(self.t_max - t)
    }

    /// The clock after step number `step` (counted from 1) of length `h` from `t`:
    /// `step dt` after a full step without an event from the grid time `(step - 1) dt`
    /// (no drift from summing), else `t + h` (a team game goes on after an event ended a
    /// step early, off the grid).
    pub fn clock_after(&self, t: f64, step: usize, h: f64, event: bool) -> f64 {
        let on_grid = step >= 1 && t == (step - 1) as f64 * self.dt;
        if !event && h == self.dt && on_grid {
            step as f64 * self.dt
        } else {
            t + h
        }
    }

    /// Whether the horizon is reached at clock `t` after `step` steps: on the grid
    /// (`t = step dt`) after [`Settings::step_count`] steps; off it (a team game after an
    /// event) once `t` is within `1e-9 dt` of `t_max`, the same tolerance.
    pub fn horizon_reached(&self, t: f64, step: usize) -> bool {
        if t == step as f64 * self.dt {
            step >= self.step_count()
        } else {
            t >= self.t_max - 1e-9 * self.dt
        }
    }

    /// How a game of one attacker and one defender at these positions is over before any
    /// step: capture (which wins a tie), the target reached, or not over (None).
    pub fn ending_at_start(
        &self,
        attacker: &Vec2,
        defender: &Vec2,
        target: &Vec2,
    ) -> Option<Ending> {
        if self.captures(attacker, defender) {
            Some(Ending::Capture)
        } else if self.arrives(attacker, target) {
            Some(Ending::TargetReached)
        } else {
            None
        }
    }

    /// Whether a defender at `defender` holds an attacker at `attacker` captured.
    pub fn captures(&self, attacker: &Vec2, defender: &Vec2) -> bool {
        (attacker - defender).norm() <= self.capture_radius
    }

    /// Whether an attacker at `attacker` has reached the target.
    pub fn arrives(&self, attacker: &Vec2, target: &Vec2) -> bool {
        (attacker - target).norm() <= self.target_radius
    }
}

/// One step's outcome: both players' new states, the event time (if an event ended the
/// step early) and the ending.
#[derive(Clone, Copy, Debug)]
pub struct Advance {
    pub attacker: Player,
    pub defender: Player,
    /// Length of the step taken (`h`, or the event time inside it).
    pub h: f64,
    pub event: Option<Ending>,
}

/// Advances both players by `h` under the constant controls `ua`, `ud`, stopping at the
/// first capture (`|x_A - x_D| <= capture_radius`) or target arrival
/// (`|x_A - target| <= target_radius`) inside the step; capture wins a tie.
#[allow(clippy::too_many_arguments)]
pub fn advance(
    attacker: &Player,
    defender: &Player,
    ua: Vec2,
    ud: Vec2,
    mu: f64,
    h: f64,
    target: Vec2,
    capture_radius: f64,
    target_radius: f64,
) -> Advance {
    let tc = first_event(
        attacker.position - defender.position,
        attacker.velocity - defender.velocity,
        ua - ud,
        capture_radius,
        mu,
        h,
    );
    let tg = first_event(
        attacker.position - target,
        attacker.velocity,
        ua,
        target_radius,
        mu,
        h,
    );
    let (h, event) = match (tc, tg) {
        (Some(c), Some(g)) if c <= g => (c, Some(Ending::Capture)),
        (Some(c), None) => (c, Some(Ending::Capture)),
        (_, Some(g)) => (g, Some(Ending::TargetReached)),
        (None, None) => (h, None),
    };
    let (xa, va) = attacker.state_under(mu, &ua, h);
    let (xd, vd) = defender.state_under(mu, &ud, h);
    Advance {
        attacker: Player {
            position: xa,
            velocity: va,
            max_accel: attacker.max_accel,
        },
        defender: Player {
            position: xd,
            velocity: vd,
            max_accel: defender.max_accel,
        },
        h,
        event,
    }
}

/// A simulated game: states at every time stamp, the controls held over every step, the
/// terminal point of the solution computed at each step (NaN where no strategy solved).
#[derive(Clone, Debug, Default)]
pub struct Trajectory {
    pub times: Vec<f64>,
    /// Per time stamp: attacker position, attacker velocity, defender position, defender
    /// velocity (8 numbers).
    pub states: Vec<[f64; 8]>,
    /// Per step: attacker control, defender control (4 numbers).
    pub controls: Vec<[f64; 4]>,
    /// Per step: the terminal point and the time to go of the solution the strategies
    /// used (NaN if none).
    pub planned: Vec<[f64; 3]>,
    pub ending: Ending,
    pub final_distance: f64,
    pub end_time: f64,
}

/// Simulates the closed-loop game; `record` keeps every state (else only the end).
/// `stop` is polled every step (Ctrl-C).
pub fn simulate(
    game: GameState,
    target: Vec2,
    attacker: &Control,
    defender: &Control,
    st: &Settings,
    record: bool,
    stop: &Stop,
) -> Result<Trajectory, CoreError> {
    let mu = game.mu;
    let mut g = game;
    let mut out = Trajectory {
        ending: Ending::Timeout,
        ..Default::default()
    };
    if record {
        out.times.push(0.0);
        out.states.push(g.row());
    }
    if let Some(e) = st.ending_at_start(&g.attacker.position, &g.defender.position, &target) {
        out.ending = e;
    }
    let mut t = 0.0;
    let mut step = 0usize;
    let mut cache = SolveCache::for_settings(st);
    while out.ending == Ending::Timeout && !st.horizon_reached(t, step) {
        stop.check()?;
        let s = State { t, game: g, target };
        cache.clear();
        let ua = control(attacker, Role::Attacker, &s, &mut cache);
        let ud = control(defender, Role::Defender, &s, &mut cache);
        let tp = cache.planned();
        let h = st.step_length(t);
        let adv = advance(
            &g.attacker,
            &g.defender,
            ua,
            ud,
            mu,
            h,
            target,
            st.capture_radius,
            st.target_radius,
        );
        g.attacker = adv.attacker;
        g.defender = adv.defender;
        step += 1;
        t = st.clock_after(t, step, adv.h, adv.event.is_some());
        if let Some(e) = adv.event {
            out.ending = e;
        }
        if record {
            out.times.push(t);
            out.states.push(g.row());
            out.controls.push([ua.x, ua.y, ud.x, ud.y]);
            out.planned.push(tp.unwrap_or([f64::NAN; 3]));
        }
    }
    if !record {
        out.times.push(t);
        out.states.push(g.row());
    }
    out.final_distance = (g.attacker.position - target).norm();
    out.end_time = t;
    Ok(out)
}

/// The judge's objective: the final distance to the target, 0 when it was reached.
pub fn objective(tr: &Trajectory) -> f64 {
    if tr.ending == Ending::TargetReached {
        0.0
    } else {
        tr.final_distance
    }
}

/// What one player of a team does in a [`team_step`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TeamPart {
    /// Left the game: not moved, in no event.
    Out,
    /// Nobody to play against: an attacker thrusts fully at the target, a defender
    /// drifts (no thrust).
    Free,
    /// Plays its part of the optimal strategies of the pair with this opponent.
    Against(usize),
    /// Plays this control, held over the step (a learner's action, a Python strategy's
    /// control); in no solved pair, in every event.
    Given(Vec2),
}

/// One team step: every player's new state and held control, the step length taken, and
/// the event that ended it early (`(Ending::Capture, attacker, Some(defender))` or
/// `(Ending::TargetReached, attacker, None)`).
#[derive(Clone, Debug)]
pub struct TeamStep {
    pub attackers: Vec<Player>,
    pub defenders: Vec<Player>,
    pub attacker_controls: Vec<Vec2>,
    pub defender_controls: Vec<Vec2>,
    pub h: f64,
    pub event: Option<(Ending, usize, Option<usize>)>,
}

/// One zero-order-hold step of a team game (the teams page of the docs): each pair named
/// in `attacker_parts` / `defender_parts` is solved once (in parallel), its players take
/// the optimal strategies' controls from that solution ([`named_control`], as in
/// [`simulate`]), and all players in the game advance by `h` under the held controls,
/// stopped at the first capture (any defender within `capture_radius` of any attacker)
/// or target arrival inside the step, found by [`first_event`]. On equal times a capture
/// wins over an arrival, and among captures (arrivals) the lowest attacker, then
/// defender, index. Parts must name players in the game (checked by the caller).
#[allow(clippy::too_many_arguments)]
pub fn team_step(
    attackers: &[Player],
    defenders: &[Player],
    attacker_parts: &[TeamPart],
    defender_parts: &[TeamPart],
    mu: f64,
    target: Vec2,
    h: f64,
    capture_radius: f64,
    target_radius: f64,
) -> TeamStep {
    use rayon::prelude::*;
    let mut pairs: Vec<(usize, usize)> = attacker_parts
        .iter()
        .enumerate()
        .filter_map(|(i, p)| match *p {
            TeamPart::Against(j) => Some((i, j)),
            _ => None,
        })
        .chain(
            defender_parts
                .iter()
                .enumerate()
                .filter_map(|(j, p)| match *p {
                    TeamPart::Against(i) => Some((i, j)),
                    _ => None,
                }),
        )
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    let solve_pair = |&(i, j): &(usize, usize)| -> (Vec2, Vec2) {
        let s = State {
            t: 0.0,
            game: GameState {
                attacker: attackers[i],
                defender: defenders[j],
                mu,
            },
            target,
        };
        let mut cache = SolveCache::default();
        let ua = named_control(Named::Optimal, Role::Attacker, &s, &mut cache);
        let ud = named_control(Named::Optimal, Role::Defender, &s, &mut cache);
        (ua, ud)
    };
    let controls: Vec<(Vec2, Vec2)> = if pairs.len() > 1 {
        pairs.par_iter().map(solve_pair).collect()
    } else {
        pairs.iter().map(solve_pair).collect()
    };
    let of = |i: usize, j: usize| controls[pairs.binary_search(&(i, j)).expect("pair")];
    let attacker_controls: Vec<Vec2> = attacker_parts
        .iter()
        .enumerate()
        .map(|(i, p)| match *p {
            TeamPart::Out => Vec2::zeros(),
            TeamPart::Free => thrust_vector(
                attackers[i].max_accel,
                unit(target - attackers[i].position, Vec2::new(1.0, 0.0)),
            ),
            TeamPart::Against(j) => of(i, j).0,
            TeamPart::Given(u) => u,
        })
        .collect();
    let defender_controls: Vec<Vec2> = defender_parts
        .iter()
        .enumerate()
        .map(|(j, p)| match *p {
            TeamPart::Against(i) => of(i, j).1,
            TeamPart::Given(u) => u,
            _ => Vec2::zeros(),
        })
        .collect();
    // the earliest event of the step; captures first on equal times
    let mut event: Option<(f64, Ending, usize, Option<usize>)> = None;
    for (i, a) in attackers.iter().enumerate() {
        if attacker_parts[i] == TeamPart::Out {
            continue;
        }
        let ua = attacker_controls[i];
        for (j, d) in defenders.iter().enumerate() {
            if defender_parts[j] == TeamPart::Out {
                continue;
            }
            let tc = first_event(
                a.position - d.position,
                a.velocity - d.velocity,
                ua - defender_controls[j],
                capture_radius,
                mu,
                h,
            );
            if let Some(tc) = tc {
                let earlier = match event {
                    None => true,
                    Some((te, kind, _, _)) => tc < te || (tc == te && kind != Ending::Capture),
                };
                if earlier {
                    event = Some((tc, Ending::Capture, i, Some(j)));
                }
            }
        }
        if let Some(tg) = first_event(a.position - target, a.velocity, ua, target_radius, mu, h) {
            if event.is_none_or(|(te, _, _, _)| tg < te) {
                event = Some((tg, Ending::TargetReached, i, None));
            }
        }
    }
    let h = event.map_or(h, |e| e.0);
    let moved = |ps: &[Player], parts: &[TeamPart], us: &[Vec2]| -> Vec<Player> {
        ps.iter()
            .zip(parts)
            .zip(us)
            .map(|((p, part), u)| {
                if *part == TeamPart::Out {
                    return *p;
                }
                let (x, v) = p.state_under(mu, u, h);
                Player {
                    position: x,
                    velocity: v,
                    max_accel: p.max_accel,
                }
            })
            .collect()
    };
    TeamStep {
        attackers: moved(attackers, attacker_parts, &attacker_controls),
        defenders: moved(defenders, defender_parts, &defender_controls),
        attacker_controls,
        defender_controls,
        h,
        event: event.map(|(_, k, i, j)| (k, i, j)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Slow reference: the first sample with |r| <= radius on a fine grid.
    fn dense_first(a: Vec2, b: Vec2, c: Vec2, radius: f64, mu: f64, h: f64) -> Option<f64> {
        let n = 200_000;
        (0..=n).map(|i| h * i as f64 / n as f64).find(|&tau| {
            // independent kinematics: direct formulas, mu > 0
            let e = (-mu * tau).exp();
            let p1 = (1.0 - e) / mu;
            let p2 = (tau - p1) / mu;
            (a + b * p1 + c * p2).norm() <= radius
        })
    }

    #[test]
    fn simulate_plans_is_simulate_per_plan() {
        let g = GameState {
            attacker: Player::new([-0.3457, 0.0517], [0.0862, 0.0338], 1.0),
            defender: Player::new([-0.6728, -0.0455], [1.6534, 0.0907], 2.0),
            mu: 1.0,
        };
        let t = Vec2::zeros();
        let st = Settings::try_new(0.01, 0.005, 0.005, 1.0).expect("settings");
        let thrust = [1.0, 0.5, 1.0, 1.0, 0.0, 0.25];
        let heading = [0.0, 1.0, 3.0, -2.0, 0.5, 0.5];
        let stop = Stop::default();
        let got = simulate_plans(
            g,
            t,
            Role::Attacker,
            Named::Optimal,
            &thrust,
            &heading,
            2,
            0.8,
            &st,
            &stop,
        )
        .expect("plans");
        for (p, v) in got.iter().enumerate() {
            let plan = Control::Plan {
                thrust: &thrust[2 * p..2 * p + 2],
                heading: &heading[2 * p..2 * p + 2],
                horizon: 0.8,
            };
            let tr = simulate(
                g,
                t,
                &plan,
                &Control::Named(Named::Optimal),
                &st,
                false,
                &stop,
            )
            .expect("simulate");
            assert_eq!(*v, objective(&tr), "plan {p}");
        }
        let bad = [1.0, 1.5];
        let e = simulate_plans(
            g,
            t,
            Role::Attacker,
            Named::Optimal,
            &bad,
            &[0.0, 0.0],
            2,
            0.8,
            &st,
            &stop,
        )
        .expect_err("thrust above the bound");
        assert!(e.to_string().starts_with("plan.thrust"), "{e}");
        let e = simulate_plans(
            g,
            t,
            Role::Attacker,
            Named::Safe,
            &thrust,
            &heading,
            2,
            0.8,
            &st,
            &stop,
        )
        .expect_err("safe is the attacker's");
        assert!(e.to_string().starts_with("opponent"), "{e}");
    }

    #[test]
    fn settings_are_checked_by_name() {
        let st = Settings::try_new(0.01, 0.005, 0.0, 2.0).expect("valid");
        assert_eq!(st.step_count(), 200);
        for ((dt, cr, tr, t_max), name) in [
            ((0.0, 0.0, 0.0, 1.0), "dt"),
            ((f64::NAN, 0.0, 0.0, 1.0), "dt"),
            ((0.01, -1.0, 0.0, 1.0), "capture_radius"),
            ((0.01, 0.0, f64::INFINITY, 1.0), "target_radius"),
            ((0.01, 0.0, 0.0, -2.0), "t_max"),
            ((1e-9, 0.0, 0.0, 1.0), "t_max / dt"),
        ] {
            let e = Settings::try_new(dt, cr, tr, t_max).expect_err(name);
            assert!(e.to_string().starts_with(name), "{name}: {e}");
        }
    }

    #[test]
    fn event_matches_dense_sampling() {
        // deterministic pseudo-random cases, including grazes and brief passes
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut found = 0;
        for _ in 0..300 {
            let a = Vec2::new(rnd(), rnd()) * 0.05;
            let b = Vec2::new(rnd(), rnd()) * 3.0;
            let c = Vec2::new(rnd(), rnd()) * 3.0;
            let mu = 0.5 + rnd().abs();
            let (radius, h) = (0.01, 0.05);
            let got = first_event(a, b, c, radius, mu, h);
            let want = dense_first(a, b, c, radius, mu, h);
            match (got, want) {
                (Some(g), Some(w)) => {
                    found += 1;
                    assert!(g <= w + 1e-12 && w - g <= h / 200_000.0 + 1e-12, "{g} {w}");
                }
                (None, None) => {}
                (Some(g), None) => {
                    // a pass shorter than the sampling step: the event time must be real
                    let p = phi(mu, g);
                    assert!((a + b * p.phi1 + c * p.phi2).norm() <= radius * (1.0 + 1e-12));
                }
                (None, Some(w)) => panic!("missed the event at {w}"),
            }
        }
        assert!(found > 30, "too few events to test: {found}");
    }

    #[test]
    fn brief_pass_between_samples_is_found() {
        // r(tau) passes the origin at tau = 0.5 with speed 10 (mu = 0): inside the disk
        // of radius 1e-3 for 2e-4 time units only
        let (a, b, c) = (Vec2::new(-5.0, 1e-4), Vec2::new(10.0, 0.0), Vec2::zeros());
        let t = first_event(a, b, c, 1e-3, 0.0, 1.0).unwrap();
        let want = 0.5 - (1e-6f64 - 1e-8).sqrt() / 10.0;
        assert!((t - want).abs() < 1e-12, "{t} {want}");
        // just outside: no event
        let a = Vec2::new(-5.0, 1.0001e-3);
        assert_eq!(first_event(a, b, c, 1e-3, 0.0, 1.0), None);
    }

    #[test]
    fn rounding_level_pieces_are_not_split_without_end() {
        // the players (nearly) together and moving together with a zero radius: |r| is
        // below the rounding slack over the whole step
        let (a, b, c) = (Vec2::new(1e-17, 0.0), Vec2::new(1e-17, 0.0), Vec2::zeros());
        assert_eq!(first_event(a, b, c, 0.0, 0.0, 0.01), None);
        // a pass through a zero radius along a line
        let (a, b) = (Vec2::new(-0.002, 0.0), Vec2::new(0.5, 0.0));
        let t = first_event(a, b, Vec2::new(0.3, 0.0), 0.0, 0.0, 0.01);
        assert!(t.is_none() || (t.unwrap() - 0.004).abs() < 1e-6);
    }

    #[test]
    fn inside_at_start_is_time_zero() {
        let z = Vec2::zeros();
        assert_eq!(
            first_event(Vec2::new(1e-3, 0.0), z, z, 1e-2, 1.0, 1.0),
            Some(0.0)
        );
        assert_eq!(first_event(Vec2::new(1.0, 0.0), z, z, 1e-2, 1.0, 1.0), None);
    }

    fn player(x: [f64; 2], v: [f64; 2], u: f64) -> Player {
        Player::new(x, v, u)
    }

    #[test]
    fn team_step_of_one_pair_is_the_two_player_step() {
        let (a, d) = (
            player([-0.3457, 0.0517], [0.0862, 0.0338], 1.0),
            player([-0.6728, -0.0455], [1.6534, 0.0907], 2.0),
        );
        let target = Vec2::zeros();
        for h in [0.0025, 0.3] {
            let st = team_step(
                &[a],
                &[d],
                &[TeamPart::Against(0)],
                &[TeamPart::Against(0)],
                1.0,
                target,
                h,
                0.005,
                0.005,
            );
            let s = State {
                t: 0.0,
                game: GameState {
                    attacker: a,
                    defender: d,
                    mu: 1.0,
                },
                target,
            };
            let mut cache = SolveCache::default();
            let ua = named_control(Named::Optimal, Role::Attacker, &s, &mut cache);
            let ud = named_control(Named::Optimal, Role::Defender, &s, &mut cache);
            let adv = advance(&a, &d, ua, ud, 1.0, h, target, 0.005, 0.005);
            assert_eq!(st.attacker_controls[0], ua);
            assert_eq!(st.defender_controls[0], ud);
            assert_eq!(st.h, adv.h);
            assert_eq!(st.attackers[0].position, adv.attacker.position);
            assert_eq!(st.defenders[0].velocity, adv.defender.velocity);
            assert_eq!(st.event.map(|e| e.0), adv.event);
        }
    }

    #[test]
    fn team_step_ties_go_to_captures_then_low_indices() {
        // two drifting defenders at the same distance from a drifting attacker, which
        // sits on the target's circle: all three events at time 0
        let a = player([0.0, 0.0], [0.0, 0.0], 1.0);
        let d = [
            player([0.01, 0.0], [0.0, 0.0], 2.0),
            player([-0.01, 0.0], [0.0, 0.0], 2.0),
        ];
        let st = team_step(
            &[a],
            &d,
            &[TeamPart::Out],
            &[TeamPart::Free, TeamPart::Free],
            1.0,
            Vec2::new(0.0, 0.01),
            0.1,
            0.01,
            0.01,
        );
        assert_eq!(st.event, None); // the attacker is out: no event
        let st = team_step(
            &[a],
            &d,
            &[TeamPart::Free],
            &[TeamPart::Free, TeamPart::Free],
            1.0,
            Vec2::new(0.0, 0.01),
            0.1,
            0.01,
            0.01,
        );
        assert_eq!(st.h, 0.0);
        assert_eq!(st.event, Some((Ending::Capture, 0, Some(0))));
        // a free attacker heads for the target at full thrust; free defenders drift
        assert_eq!(st.attacker_controls[0], Vec2::new(0.0, 1.0));
        assert_eq!(st.defender_controls[1], Vec2::zeros());
    }

    /// `safe_path` holds the thrust and heading of its first safe solve until that
    /// solve's planned arrival, and solves again only then; `safe` re-plans every step.
    /// The paper's case 3 (a defender win; the safe terminal point is reached at about
    /// 1.95). The arrival is read where the attacker's solve is the only one (a defender
    /// holding a plan): with a re-solving defender the recorded plan is the defender's.
    #[test]
    fn safe_path_holds_its_control_until_the_planned_arrival() {
        let g = GameState {
            attacker: Player::new([0.0, -5.0], [0.0, 0.0], 1.0),
            defender: Player::new([-0.5, -4.9], [2.0, 0.0], 2.0),
            mu: 1.0,
        };
        let st = Settings {
            dt: 0.01,
            capture_radius: 0.005,
            target_radius: 0.005,
            t_max: 4.0,
        };
        let stop = Stop::default();
        let passive = Control::Plan {
            thrust: &[0.0],
            heading: &[0.0],
            horizon: 1.0,
        };
        let run = |a: Named, d: &Control| {
            simulate(g, Vec2::zeros(), &Control::Named(a), d, &st, true, &stop).unwrap()
        };
        let optimal = Control::Named(Named::Optimal);
        // the planned arrival of the first commitment, and its re-solve there
        let alone = run(Named::SafePath, &passive);
        let arrival = alone.planned[0][2];
        assert!(arrival > 1.0 && arrival < 3.0, "planned arrival {arrival}");
        let first_change = |tr: &Trajectory| {
            tr.controls
                .iter()
                .position(|c| c[..2] != tr.controls[0][..2])
        };
        let k = first_change(&alone).expect("a new solve after the arrival");
        assert!(alone.times[k] >= arrival && alone.times[k] < arrival + st.dt);
        assert!(alone.planned[k][2].is_finite() && alone.planned[k - 1][2].is_nan());
        // against the re-solving defender the same commitment is held up to the arrival
        let held = run(Named::SafePath, &optimal);
        assert_eq!(held.controls[0][..2], alone.controls[0][..2]);
        if let Some(k) = first_change(&held) {
            assert!(
                held.times[k] >= arrival,
                "changed at {} < {arrival}",
                held.times[k]
            );
        }
        assert!(held.end_time > 1.0);
        // the re-planning attacker changes its control well before that arrival
        let replanned = run(Named::Safe, &optimal);
        assert_eq!(replanned.controls[0][..2], alone.controls[0][..2]);
        let k = first_change(&replanned).expect("safe never re-planned");
        assert!(replanned.times[k] < 0.5 * arrival);
    }
}
