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
//!
//! Its parts: `events` (the event search), `strategies` (what each player plays), `play`
//! (settings, clock and the closed loop) and `teams` (the team step).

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

mod events;
mod play;
mod strategies;
mod teams;

pub use self::events::*;
pub use self::play::*;
pub use self::strategies::*;
pub use self::teams::*;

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
