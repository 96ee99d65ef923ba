//! One game played: the settings and the clock, the zero-order-hold advance, the
//! closed loop of two players and the judge's plan loop.

use super::*;

/// Most steps one simulation may take.
pub const MAX_STEPS: f64 = 5e7;

/// Settings of one simulation.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    pub dt: f64,
    pub capture_radius: f64,
    pub target_radius: f64,
    pub t_max: f64,
}

/// `v` when finite and positive, else the error that names it.
pub(super) fn positive(name: &str, v: f64) -> Result<f64, CoreError> {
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
/// (the core's, where Python callables play too, the environments' and the team game's,
/// through the binding).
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
        let ua = control(attacker, Role::Attacker, &s, &mut cache)?;
        let ud = control(defender, Role::Defender, &s, &mut cache)?;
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
