//! Learning environments: many independent games stepped at once, each exactly as
//! [`crate::sim::simulate`] steps its game (the same strategies, the same zero-order-hold
//! step with its certified event search, the same clock), with some controls given by the
//! caller (the learners') instead of a strategy.
//!
//! A learner's action is a thrust vector; [`clip_to_disk`] maps it into the player's
//! disk `|u| <= u_max` (the one rule of the environments' action spaces).

use rayon::prelude::*;

use crate::error::{CoreError, Stop};
use crate::kinematics::Vec2;
use crate::sim::{advance, named_control, Ending, Named, Role, Settings, SolveCache, State};
use crate::solve::{state_row, Solver, Winner};
use crate::tangency::GameState;

/// Ending code of a game that goes on (one past the [`Ending`] codes).
pub const RUNNING: u8 = 255;

pub use crate::sim::{clip_to_disk, CLIP_SLACK};

/// One game of an environment: its state and clock.
#[derive(Clone, Copy, Debug)]
pub struct EnvGame {
    /// Attacker position, attacker velocity, defender position, defender velocity.
    pub state: [f64; 8],
    pub t: f64,
    pub steps: u64,
    /// [`RUNNING`] or an [`Ending`] code.
    pub ending: u8,
}

/// Who controls each player: a given control (already in its disk) or a named strategy.
#[derive(Clone, Copy, Debug)]
pub enum Source {
    Given(Vec2),
    Strategy(Named),
}

/// The constants shared by the games of an environment.
#[derive(Clone, Copy, Debug)]
pub struct EnvConstants {
    pub ua: f64,
    pub ud: f64,
    pub mu: f64,
    pub target: Vec2,
    pub settings: Settings,
}

fn players(s: &[f64; 8], c: &EnvConstants) -> GameState {
    state_row(s, c.ua, c.ud, c.mu)
}

/// The ending of a state before any step (as [`crate::sim::simulate`] checks at `t = 0`):
/// capture, target reached, or [`RUNNING`].
pub fn initial_ending(s: &[f64; 8], c: &EnvConstants) -> u8 {
    let g = players(s, c);
    c.settings
        .ending_at_start(&g.attacker.position, &g.defender.position, &c.target)
        .map_or(RUNNING, Ending::code)
}

/// One step of `game` with the attacker's and the defender's control sources; returns
/// the controls played. A game that has ended is left as it is (controls zero).
///
/// Equal to a step of [`crate::sim::simulate`] bitwise: one solve of the state shared by
/// both strategies, the step `min(dt, t_max - t)` stopped at the first event, the clock
/// `steps dt` after a full step, and the horizon reached after [`Settings::step_count`] steps.
pub fn env_step(
    game: &mut EnvGame,
    attacker: Source,
    defender: Source,
    c: &EnvConstants,
) -> [Vec2; 2] {
    if game.ending != RUNNING {
        return [Vec2::zeros(); 2];
    }
    let st = &c.settings;
    let g = players(&game.state, c);
    let s = State {
        t: game.t,
        game: g,
        target: c.target,
    };
    let mut cache = SolveCache::for_settings(st);
    let mut play = |src: Source, role: Role| match src {
        Source::Given(u) => u,
        Source::Strategy(n) => named_control(n, role, &s, &mut cache),
    };
    let ua = play(attacker, Role::Attacker);
    let ud = play(defender, Role::Defender);
    let h = st.step_length(game.t);
    let adv = advance(
        &g.attacker,
        &g.defender,
        ua,
        ud,
        c.mu,
        h,
        c.target,
        st.capture_radius,
        st.target_radius,
    );
    game.steps += 1;
    game.t = st.clock_after(game.t, game.steps as usize, adv.h, adv.event.is_some());
    game.state = GameState {
        attacker: adv.attacker,
        defender: adv.defender,
        mu: c.mu,
    }
    .row();
    game.ending = match adv.event {
        Some(e) => e.code(),
        None if st.horizon_reached(game.t, game.steps as usize) => Ending::Timeout.code(),
        None => RUNNING,
    };
    [ua, ud]
}

/// Steps every game of `games` in parallel: game `k` with `attacker(k)` and `defender(k)`
/// as its control sources. `stop` is polled between blocks of games (Ctrl-C).
pub fn env_step_many(
    games: &mut [EnvGame],
    controls: &mut [[Vec2; 2]],
    sources: &(dyn Fn(usize) -> (Source, Source) + Sync),
    c: &EnvConstants,
    stop: &Stop,
) -> Result<(), CoreError> {
    const BLOCK: usize = 256;
    games
        .par_chunks_mut(BLOCK)
        .zip(controls.par_chunks_mut(BLOCK))
        .enumerate()
        .try_for_each(|(b, (gs, cs))| {
            stop.check()?;
            for (i, (g, u)) in gs.iter_mut().zip(cs.iter_mut()).enumerate() {
                let (sa, sd) = sources(b * BLOCK + i);
                *u = env_step(g, sa, sd, c);
            }
            Ok(())
        })
}

/// What the solver says about a state, for a learner of `role`: its optimal control
/// (what the `optimal` strategy plays there, bitwise), the value (NaN for an attacker
/// win), whether the attacker wins, and the certificate's caveat mask (0: certified).
#[derive(Clone, Copy, Debug, Default)]
pub struct Expert {
    pub control: Vec2,
    pub value: f64,
    pub attacker_wins: bool,
    pub caveats: u8,
}

/// The [`Expert`] of state `s` (full solve, R_III included).
pub fn expert(s: &[f64; 8], role: Role, c: &EnvConstants) -> Expert {
    let g = players(s, c);
    let sol = Solver::new(g, c.target, true).solve();
    let (accel, heading) = match role {
        Role::Attacker => (sol.attacker_thrust, sol.attacker_heading),
        Role::Defender => (sol.defender_thrust, sol.defender_heading),
    };
    let n = heading.x.hypot(heading.y);
    let unit = if n > 0.0 && n.is_finite() {
        heading / n
    } else {
        Vec2::zeros()
    };
    Expert {
        control: unit * accel,
        value: sol.value,
        attacker_wins: sol.winner == Winner::Attacker,
        caveats: sol.caveats.bits(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{simulate, Control};

    fn constants() -> EnvConstants {
        EnvConstants {
            ua: 1.0,
            ud: 2.0,
            mu: 1.0,
            target: Vec2::new(0.0, 0.0),
            settings: Settings {
                dt: 0.01,
                capture_radius: 0.05,
                target_radius: 0.05,
                t_max: 3.0,
            },
        }
    }

    #[test]
    fn clip_keeps_the_disk_and_scales_the_rest() {
        let u = Vec2::new(0.3, -0.4);
        assert_eq!(clip_to_disk(u, 1.0), Some(u));
        let v = clip_to_disk(Vec2::new(3.0, 4.0), 2.0).unwrap();
        assert!((v.norm() - 2.0).abs() < 1e-15 && (v.x / v.y - 0.75).abs() < 1e-15);
        assert_eq!(clip_to_disk(Vec2::new(f64::NAN, 0.0), 1.0), None);
        assert_eq!(clip_to_disk(Vec2::new(f64::INFINITY, 0.0), 1.0), None);
        // finite entries whose length overflows: still scaled onto the rim
        let big = clip_to_disk(Vec2::new(1.7e308, 1.7e308), 1.0).unwrap();
        assert!((big.x - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-15 && big.x == big.y);
    }

    /// Games stepped with the expert's control for one role and a strategy for the other
    /// are `simulate`'s games with `optimal` in that role, bitwise.
    #[test]
    fn expert_play_is_simulate_bitwise() {
        let c = constants();
        let mut r = crate::testing::uniform(17);
        for role in [Role::Attacker, Role::Defender] {
            for _ in 0..6 {
                let s: [f64; 8] =
                    std::array::from_fn(|k| if k % 4 < 2 { 2.0 } else { 0.8 } * r(-1.0, 1.0));
                let opp = if role == Role::Attacker {
                    Named::Robust
                } else {
                    Named::Optimal
                };
                let (ca, cd) = match role {
                    Role::Attacker => (Control::Named(Named::Optimal), Control::Named(opp)),
                    Role::Defender => (Control::Named(opp), Control::Named(Named::Optimal)),
                };
                let g0 = players(&s, &c);
                let tr =
                    simulate(g0, c.target, &ca, &cd, &c.settings, true, &Stop::default()).unwrap();
                let mut game = EnvGame {
                    state: s,
                    t: 0.0,
                    steps: 0,
                    ending: initial_ending(&s, &c),
                };
                let mut k = 0;
                while game.ending == RUNNING {
                    let e = expert(&game.state, role, &c);
                    let src = Source::Given(
                        clip_to_disk(e.control, if role == Role::Attacker { c.ua } else { c.ud })
                            .unwrap(),
                    );
                    let (sa, sd) = match role {
                        Role::Attacker => (src, Source::Strategy(opp)),
                        Role::Defender => (Source::Strategy(opp), src),
                    };
                    env_step(&mut game, sa, sd, &c);
                    k += 1;
                    assert_eq!(game.state, tr.states[k], "step {k}");
                    assert_eq!(game.t, tr.times[k]);
                }
                assert_eq!(k, tr.states.len() - 1);
                assert_eq!(game.ending, tr.ending.code());
            }
        }
    }
}
