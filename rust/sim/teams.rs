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

/// How one attacker's part of a team game ended: captured (by `captor`), at the target,
/// or still playing at the horizon (`Ending::Timeout`); when and where.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fate {
    pub ending: Ending,
    pub t: f64,
    pub position: Vec2,
    pub captor: Option<usize>,
}

/// Each defender in the game, in increasing order, with the attacker it is assigned
/// (None: unassigned).
pub type DefenderMap = Vec<(usize, Option<usize>)>;

/// What the team loop asks of its caller: the assignment rule and a check between steps.
pub trait TeamHost {
    /// The lexicographic assignment (the teams page of the docs) of `n` attackers and
    /// `m` defenders from their pairwise games (`value` and `defender_wins`, row-major
    /// `n x m`): the row assigned to each column, or None.
    fn assign(
        &self,
        value: &[f64],
        defender_wins: &[bool],
        n: usize,
        m: usize,
    ) -> Result<Vec<Option<usize>>, CoreError>;
    /// Called before every step; an error ends the game with it (Ctrl-C).
    fn poll(&self) -> Result<(), CoreError>;
}

/// How a team game reassigns: every `reassign_every` steps, to an assignment that keeps
/// more attackers out, or as many with a sum of values larger by `hysteresis` (relative).
#[derive(Clone, Copy, Debug)]
pub struct Reassign {
    pub every: usize,
    pub hysteresis: f64,
}

/// A played team game: the clock, every player's state `(x, y, vx, vy)` at every time
/// (row-major, time by player), each attacker's fate, the assignments in force from
/// each time on, and how often each defender's assignment changed.
#[derive(Clone, Debug, Default)]
pub struct TeamPlay {
    pub times: Vec<f64>,
    pub attackers: Vec<[f64; 4]>,
    pub defenders: Vec<[f64; 4]>,
    pub fates: Vec<Fate>,
    pub assignments: Vec<(f64, DefenderMap)>,
    pub switches: Vec<u64>,
}

/// The pairwise games of the players still in the game: their indices (increasing), and
/// the games' values and whether the defender wins (row-major, attackers by defenders),
/// None where a side is empty.
#[derive(Clone, Debug, Default)]
pub struct PairGames {
    pub attackers: Vec<usize>,
    pub defenders: Vec<usize>,
    pub games: Option<(Vec<f64>, Vec<bool>)>,
}

impl PairGames {
    /// (attackers kept out, the sum of their values) of an assignment in these pairs:
    /// the assigned pairs the defender wins.
    pub fn score(&self, map: &DefenderMap) -> (usize, f64) {
        let Some((v, w)) = &self.games else {
            return (0, 0.0);
        };
        let (mut kept, mut total) = (0usize, 0.0);
        for &(j, i) in map {
            let (Some(i), Ok(pj)) = (i, self.defenders.binary_search(&j)) else {
                continue;
            };
            if let Ok(pi) = self.attackers.binary_search(&i) {
                let k = pi * self.defenders.len() + pj;
                if w[k] {
                    kept += 1;
                    total += v[k];
                }
            }
        }
        (kept, total)
    }
}

/// The attacker `map` assigns defender `j` (None: unassigned or not in the map).
fn lookup(map: &DefenderMap, j: usize) -> Option<usize> {
    map.iter().find(|e| e.0 == j).and_then(|e| e.1)
}

/// The reassignment rule (the teams page of the docs): from the assignment in force,
/// `current`, and the best one of the pairs now, `new`: `new` where it keeps more
/// attackers out, or as many with a sum of values larger by more than `hysteresis`
/// (relative), or where an assigned attacker is gone, or when `force`d, and never where
/// it is worse; else `current` with the players gone dropped.
pub fn choose_assignment(
    current: &DefenderMap,
    new: DefenderMap,
    pairs: &PairGames,
    alive_a: &[bool],
    alive_d: &[bool],
    hysteresis: f64,
    force: bool,
) -> DefenderMap {
    let cur: DefenderMap = current
        .iter()
        .filter(|e| alive_d[e.0])
        .map(|&(j, i)| (j, i.filter(|&i| alive_a[i])))
        .collect();
    let broken = cur
        .iter()
        .any(|&(j, ci)| lookup(current, j).is_some() && ci.is_none());
    let (s_new, s_cur) = (pairs.score(&new), pairs.score(&cur));
    let better = s_new.0 > s_cur.0
        || (s_new.0 == s_cur.0 && s_new.1 > s_cur.1 + hysteresis * s_cur.1.abs().max(1e-12));
    let not_worse = s_new.0 > s_cur.0 || (s_new.0 == s_cur.0 && s_new.1 >= s_cur.1);
    if (better || broken || force) && not_worse {
        new
    } else {
        cur
    }
}

fn state4(p: &Player) -> [f64; 4] {
    [p.position.x, p.position.y, p.velocity.x, p.velocity.y]
}

/// The closed-loop team game (the teams page of the docs): the defenders assigned to the
/// attackers by the pairwise games ([`TeamHost::assign`]), reassigned every
/// `reassign.every` steps and after every capture or arrival; a defender whose attacker is
/// gone chases the nearest attacker left, who then plays that pair too; every step one
/// [`team_step`]. `attacker_strategies[i]` / `defender_strategies[j]` is what the player
/// plays in its pair instead of the optimal strategy (None: the optimal one, solved in
/// the step), with a cache of its own (a `safe_path` commitment is the player's); an
/// attacker nobody plays against heads for the target at full thrust. Events end a step
/// early and the clock goes on from the event's time, to the horizon of `st`.
#[allow(clippy::too_many_arguments)]
pub fn play_team(
    attackers: &[Player],
    defenders: &[Player],
    mu: f64,
    target: Vec2,
    attacker_strategies: &[Option<Control>],
    defender_strategies: &[Option<Control>],
    st: &Settings,
    reassign: Reassign,
    host: &dyn TeamHost,
) -> Result<TeamPlay, CoreError> {
    use rayon::prelude::*;
    let (n, m) = (attackers.len(), defenders.len());
    let mut a: Vec<Player> = attackers.to_vec();
    let mut d: Vec<Player> = defenders.to_vec();
    let (mut alive_a, mut alive_d) = (vec![true; n], vec![true; m]);
    let mut fates: Vec<Option<Fate>> = vec![None; n];
    let mut out = TeamPlay {
        switches: vec![0; m],
        ..TeamPlay::default()
    };
    let mut t = 0.0;

    let pairwise = |a: &[Player],
                    d: &[Player],
                    alive_a: &[bool],
                    alive_d: &[bool]|
     -> Result<PairGames, CoreError> {
        let ia: Vec<usize> = (0..n).filter(|&i| alive_a[i]).collect();
        let jd: Vec<usize> = (0..m).filter(|&j| alive_d[j]).collect();
        if ia.is_empty() || jd.is_empty() {
            return Ok(PairGames {
                attackers: ia,
                defenders: jd,
                games: None,
            });
        }
        let games = ia
            .iter()
            .flat_map(|&i| jd.iter().map(move |&j| (i, j)))
            .map(|(i, j)| {
                GameState::try_new(a[i], d[j], mu)
                    .map_err(|e| e.within(&format!("pair (attacker {i}, defender {j})")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let sols: Vec<Solution> = games
            .par_iter()
            .map(|g| Solver::new(*g, target, true).solve())
            .collect();
        let value = sols.iter().map(|s| s.value).collect();
        let wins = sols.iter().map(|s| s.winner == Winner::Defender).collect();
        Ok(PairGames {
            attackers: ia,
            defenders: jd,
            games: Some((value, wins)),
        })
    };
    let full_assignment = |pw: &PairGames, alive_d: &[bool]| -> Result<DefenderMap, CoreError> {
        let (ia, jd) = (&pw.attackers, &pw.defenders);
        match &pw.games {
            None => Ok((0..m).filter(|&j| alive_d[j]).map(|j| (j, None)).collect()),
            Some((v, w)) => host.assign(v, w, ia.len(), jd.len()).map(|cols| {
                cols.iter()
                    .enumerate()
                    .map(|(jj, ii)| (jd[jj], ii.map(|ii| ia[ii])))
                    .collect()
            }),
        }
    };
    let mut d2a: DefenderMap = full_assignment(&pairwise(&a, &d, &alive_a, &alive_d)?, &alive_d)?;
    out.assignments.push((0.0, d2a.clone()));
    let reassign_now = |force: bool,
                        t: f64,
                        a: &[Player],
                        d: &[Player],
                        alive_a: &[bool],
                        alive_d: &[bool],
                        d2a: &mut DefenderMap,
                        out: &mut TeamPlay|
     -> Result<(), CoreError> {
        let pw = pairwise(a, d, alive_a, alive_d)?;
        let new = full_assignment(&pw, alive_d)?;
        let chosen = choose_assignment(d2a, new, &pw, alive_a, alive_d, reassign.hysteresis, force);
        if chosen != *d2a {
            for &(j, i) in &chosen {
                if i != lookup(d2a, j) {
                    out.switches[j] += 1;
                }
            }
            *d2a = chosen;
            out.assignments.push((t, d2a.clone()));
        }
        Ok(())
    };

    let record = |out: &mut TeamPlay, t: f64, a: &[Player], d: &[Player]| {
        out.times.push(t);
        out.attackers.extend(a.iter().map(state4));
        out.defenders.extend(d.iter().map(state4));
    };
    record(&mut out, t, &a, &d);
    // over at t = 0? a capture first, then the target
    for i in 0..n {
        for j in 0..m {
            if fates[i].is_none() && alive_d[j] && st.captures(&a[i].position, &d[j].position) {
                fates[i] = Some(Fate {
                    ending: Ending::Capture,
                    t: 0.0,
                    position: a[i].position,
                    captor: Some(j),
                });
                alive_a[i] = false;
                alive_d[j] = false;
            }
        }
        if fates[i].is_none() && st.arrives(&a[i].position, &target) {
            fates[i] = Some(Fate {
                ending: Ending::TargetReached,
                t: 0.0,
                position: a[i].position,
                captor: None,
            });
            alive_a[i] = false;
        }
    }
    let mut caches_a: Vec<SolveCache> = (0..n).map(|_| SolveCache::for_settings(st)).collect();
    let mut caches_d: Vec<SolveCache> = (0..m).map(|_| SolveCache::for_settings(st)).collect();
    let mut step = 0usize;
    while alive_a.iter().any(|&x| x) && !st.horizon_reached(t, step) {
        host.poll()?;
        if step > 0 && step % reassign.every == 0 {
            reassign_now(false, t, &a, &d, &alive_a, &alive_d, &mut d2a, &mut out)?;
        }
        // who plays against whom: the assigned pairs; a free defender chases the nearest
        // attacker left (the lowest index on a tie), who then plays their pair too
        let live: Vec<usize> = (0..n).filter(|&i| alive_a[i]).collect();
        let mut opp_d: Vec<Option<usize>> = vec![None; m];
        for j in (0..m).filter(|&j| alive_d[j]) {
            let mine = match lookup(&d2a, j) {
                Some(i) if alive_a[i] => i,
                _ => {
                    let dist = |k: usize| {
                        let r = a[k].position - d[j].position;
                        r.x.hypot(r.y)
                    };
                    *live
                        .iter()
                        .min_by(|&&k, &&l| dist(k).total_cmp(&dist(l)).then(k.cmp(&l)))
                        .expect("an attacker is left")
                }
            };
            opp_d[j] = Some(mine);
        }
        let mut a2d: Vec<Option<usize>> = vec![None; n];
        for &(j, i) in &d2a {
            if let Some(i) = i {
                if alive_d[j] && alive_a[i] {
                    a2d[i] = Some(j);
                }
            }
        }
        for (j, o) in opp_d.iter().enumerate() {
            if let Some(i) = *o {
                a2d[i].get_or_insert(j);
            }
        }
        let mut parts_a: Vec<TeamPart> = (0..n)
            .map(|i| match (alive_a[i], a2d[i]) {
                (false, _) => TeamPart::Out,
                (true, Some(j)) => TeamPart::Against(j),
                (true, None) => TeamPart::Free,
            })
            .collect();
        let mut parts_d: Vec<TeamPart> = (0..m)
            .map(|j| opp_d[j].map_or(TeamPart::Out, TeamPart::Against))
            .collect();
        // the players' own strategies in their pairs, each with its own cache
        let pair_state = |i: usize, j: usize| State {
            t,
            game: GameState {
                attacker: a[i],
                defender: d[j],
                mu,
            },
            target,
        };
        for i in 0..n {
            if let (Some(src), TeamPart::Against(j)) = (&attacker_strategies[i], parts_a[i]) {
                caches_a[i].clear();
                let u = control(src, Role::Attacker, &pair_state(i, j), &mut caches_a[i])?;
                let u = clip_given(
                    || format!("the attacker {i} strategy's control"),
                    u,
                    a[i].max_accel,
                )?;
                parts_a[i] = TeamPart::Given(u);
            }
        }
        for j in 0..m {
            if let (Some(src), TeamPart::Against(i)) = (&defender_strategies[j], parts_d[j]) {
                caches_d[j].clear();
                let u = control(src, Role::Defender, &pair_state(i, j), &mut caches_d[j])?;
                let u = clip_given(
                    || format!("the defender {j} strategy's control"),
                    u,
                    d[j].max_accel,
                )?;
                parts_d[j] = TeamPart::Given(u);
            }
        }
        let h = st.step_length(t);
        let s = team_step(
            &a,
            &d,
            &parts_a,
            &parts_d,
            mu,
            target,
            h,
            st.capture_radius,
            st.target_radius,
        );
        a = s.attackers;
        d = s.defenders;
        step += 1;
        t = st.clock_after(t, step, s.h, s.event.is_some());
        if let Some((kind, i, captor)) = s.event {
            fates[i] = Some(Fate {
                ending: kind,
                t,
                position: a[i].position,
                captor,
            });
            alive_a[i] = false;
            if let (Ending::Capture, Some(j)) = (kind, captor) {
                alive_d[j] = false;
            }
            if alive_a.iter().any(|&x| x) {
                reassign_now(true, t, &a, &d, &alive_a, &alive_d, &mut d2a, &mut out)?;
            }
        }
        record(&mut out, t, &a, &d);
    }
    out.fates = fates
        .iter()
        .enumerate()
        .map(|(i, f)| {
            f.unwrap_or(Fate {
                ending: Ending::Timeout,
                t,
                position: a[i].position,
                captor: None,
            })
        })
        .collect();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pairwise values that swap their order at every reassignment, by 1 %: with a 5 %
    /// hysteresis the defender keeps its attacker; without it, it switches every time.
    #[test]
    fn hysteresis_limits_switches_on_near_ties() {
        let alive = [true, true];
        for (hysteresis, expected) in [(0.05, 0), (0.0, 9)] {
            let mut current: DefenderMap = vec![(0, Some(1))];
            let mut switches = 0;
            for k in 0..9 {
                let value = if k % 2 == 0 {
                    vec![1.01, 1.0]
                } else {
                    vec![1.0, 1.01]
                };
                let best = if k % 2 == 0 { 0 } else { 1 };
                let pairs = PairGames {
                    attackers: vec![0, 1],
                    defenders: vec![0],
                    games: Some((value, vec![true, true])),
                };
                let chosen = choose_assignment(
                    &current,
                    vec![(0, Some(best))],
                    &pairs,
                    &alive,
                    &[true],
                    hysteresis,
                    false,
                );
                if chosen != current {
                    switches += 1;
                    current = chosen;
                }
            }
            assert_eq!(switches, expected, "hysteresis {hysteresis}");
        }
    }

    /// More attackers kept out wins over any sum of values; a worse assignment is never
    /// taken, not even when forced; a gone attacker frees its defender.
    #[test]
    fn the_rule_is_lexicographic_and_drops_the_players_gone() {
        let pairs = PairGames {
            attackers: vec![0, 1],
            defenders: vec![0, 1],
            games: Some((vec![5.0, 0.1, 0.1, 0.2], vec![true, false, false, true])),
        };
        let (a, d) = ([true, true], [true, true]);
        let two: DefenderMap = vec![(0, Some(0)), (1, Some(1))];
        let one: DefenderMap = vec![(0, Some(1)), (1, Some(0))];
        assert_eq!(pairs.score(&two), (2, 5.2));
        assert_eq!(pairs.score(&one), (0, 0.0));
        assert_eq!(
            choose_assignment(&one, two.clone(), &pairs, &a, &d, 10.0, false),
            two
        );
        assert_eq!(
            choose_assignment(&two, one.clone(), &pairs, &a, &d, 0.0, true),
            two
        );
        // attacker 0 and defender 1 gone: defender 0's attacker is gone, so the new
        // assignment of the pairs left is taken, though it keeps nobody out
        let left = PairGames {
            attackers: vec![1],
            defenders: vec![0],
            games: Some((vec![0.1], vec![false])),
        };
        let (alive_a, alive_d) = ([false, true], [true, false]);
        let new: DefenderMap = vec![(0, Some(1))];
        assert_eq!(
            choose_assignment(&two, new.clone(), &left, &alive_a, &alive_d, 0.0, false),
            new
        );
        // without a broken pair nor a better score, the current one stays (less the gone)
        let kept = choose_assignment(
            &one,
            two.clone(),
            &left,
            &[true, true],
            &[true, false],
            0.0,
            false,
        );
        assert_eq!(kept, vec![(0, Some(1))]);
    }
}
