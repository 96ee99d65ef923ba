//! One step of a team game: every named pair solved once, all players advanced under
//! held controls to the first event.

use super::*;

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
