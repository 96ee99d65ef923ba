//! The named feedback strategies and the plans of the judge: what each player plays
//! at a state.

use super::*;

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

/// A control computed outside the core, at every step of the core's loop (the binding's
/// Python callables): the thrust vector of `role` at state `s`, or
/// [`CoreError::External`] with the source keeping its own error. The loop only calls
/// it; whatever lock the source needs (the GIL) it takes for the call alone.
pub trait Feedback: Sync {
    fn control(&self, role: Role, s: &State) -> Result<Vec2, CoreError>;
}

impl std::fmt::Debug for dyn Feedback + '_ {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Feedback")
    }
}

/// One player's control source.
#[derive(Clone, Copy, Debug)]
pub enum Control<'a> {
    Named(Named),
    /// A control from outside the core, asked at every step (see [`Feedback`]).
    Feedback(&'a dyn Feedback),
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
pub(super) fn unit(d: Vec2, fallback: Vec2) -> Vec2 {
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

/// Relative slack of [`clip_to_disk`]: a control up to `u_max (1 + CLIP_SLACK)` long is
/// played as given, so the solver's own controls (unit heading times thrust, whose length
/// can exceed the thrust by an ulp) pass unchanged.
pub const CLIP_SLACK: f64 = 1e-12;

/// `u` mapped into the disk `|u| <= u_max`: unchanged inside it (with [`CLIP_SLACK`]),
/// scaled onto its rim outside. `None` for a control with a NaN or infinite entry.
pub fn clip_to_disk(u: Vec2, u_max: f64) -> Option<Vec2> {
    if !(u.x.is_finite() && u.y.is_finite()) {
        return None;
    }
    let n = u.x.hypot(u.y);
    Some(if n <= u_max * (1.0 + CLIP_SLACK) {
        u
    } else {
        // scaled by the larger entry first: |u| itself may overflow for finite entries
        let m = u.x.abs().max(u.y.abs());
        let w = u / m;
        w * (u_max / w.x.hypot(w.y))
    })
}

/// [`clip_to_disk`] of a control a caller gives, or the error that names it (`name`)
/// when an entry is NaN or infinite: the one check of every given control (team steps,
/// team strategies, environments).
pub fn clip_given(name: impl FnOnce() -> String, u: Vec2, u_max: f64) -> Result<Vec2, CoreError> {
    clip_to_disk(u, u_max).ok_or_else(|| {
        CoreError::invalid(
            ErrorKind::NotFinite,
            name(),
            "finite",
            format!("({}, {})", num(u.x), num(u.y)),
        )
    })
}

/// The thrust vector `accel * heading / |heading|` (zero where the heading is zero).
#[inline]
pub(super) fn thrust_vector(accel: f64, heading: Vec2) -> Vec2 {
    unit(heading, Vec2::zeros()) * accel
}

/// Full thrust toward the point where the isochrones first become internally tangent
/// (at `T*`): the touching point lies on the ray from `c_D` through `c_A`.
pub(super) fn optimal_pursuit(s: &State, u_max: f64) -> Vec2 {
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
pub(super) fn first_inside(s: &State, ua: Vec2, t_end: f64) -> Option<f64> {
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
        Role::Attacker => thrust_vector(sol.attacker_thrust, sol.attacker_heading),
        Role::Defender => thrust_vector(sol.defender_thrust, sol.defender_heading),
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
            let ua = sol.attacker_heading * sol.attacker_thrust;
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

/// The control of `src` for `role` at state `s` (an error only from a [`Feedback`]).
pub fn control(
    src: &Control,
    role: Role,
    s: &State,
    cache: &mut SolveCache,
) -> Result<Vec2, CoreError> {
    Ok(match *src {
        Control::Named(n) => named_control(n, role, s, cache),
        Control::Feedback(f) => f.control(role, s)?,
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
    })
}
