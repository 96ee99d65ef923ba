//! The feasibility test at a point of a curve: the players' roots there, the dominance
//! regions they give (ADR, R_III with its thrust), and the safe-path filter
//! (docs/theory: Feasible terminal points).

use super::*;

impl Solver {
    /// Whether the attacker's Normal path with thrust `u` that arrives at x at t stays
    /// strictly outside the defender's disk before t (certified; the last 1e-9 of the
    /// time, where both paths meet at x, excluded).
    pub(super) fn safe_path(&self, x: &Vec2, t: f64, u: f64) -> bool {
        self.cl.path_safe_with(x, t, u, t * (1.0 - 1e-9))
    }

    pub(super) fn game(&self) -> &GameState {
        &self.cl.game
    }

    /// Label of a point, R_III demoted to CAPTURE when excluded.
    pub(super) fn label(&self, x: &Vec2) -> Label {
        let mut h = Hints::default();
        let c = self.cl.classify(*x, &mut h);
        if c.label == Label::RIII && !self.include_r_iii {
            Label::Capture
        } else {
            c.label
        }
    }

    /// Whether the ADR side of the point x of L (time t) is R_I rather than R_II: the label
    /// at a small offset across L, along the gradient of `tD - tA` (eq. dtdx) towards the
    /// side where the attacker comes first or last as `attacker_first` says; where that
    /// probe is not ADR (a corner), the labels on a small circle around x.
    pub(super) fn r_i_nearby(&self, x: &Vec2, t: f64, attacker_first: bool) -> bool {
        let r = PROBE * (self.scale + x.norm());
        let n = self.cl.defender.gradient(x, t) - self.cl.attacker.gradient(x, t);
        let n = if attacker_first { n } else { -n } / n.norm();
        if n.x.is_finite() && n.y.is_finite() {
            match self.label(&(x + n * r)) {
                Label::RI => return true,
                Label::RII => return false,
                _ => {}
            }
        }
        (0..PROBE_DIRECTIONS).any(|k| {
            let th = std::f64::consts::TAU * (k as f64 + 0.5) / PROBE_DIRECTIONS as f64;
            self.label(&(x + Vec2::new(th.cos(), th.sin()) * r)) == Label::RI
        })
    }

    // ----- the exact tests, from the roots -------------------------------------------

    /// Whether attacker root `i` comes before defender root `m` (the pair's order where
    /// it is the pair).
    #[inline]
    pub(super) fn before(ta: &Roots, i: usize, td: &Roots, m: usize, pair: Option<Pair>) -> bool {
        match pair {
            Some(p) if p.j == i && p.k == m => p.attacker_first,
            _ => ta.t[i] < td.t[m],
        }
    }

    /// The ADR predicate (docs/theory: Dominance regions) from the roots: some attacker root before T* at which
    /// the point is outside the defender's disk (an even number of defender roots before).
    pub(super) fn adr_with(&self, ta: &Roots, td: &Roots, pair: Option<Pair>) -> bool {
        (0..ta.count as usize).any(|i| {
            ta.t[i] < self.cl.t_star && {
                let n = (0..td.count as usize)
                    .filter(|&m| !Self::before(ta, i, td, m, pair))
                    .count();
                n % 2 == 0
            }
        })
    }

    /// The R_III predicate (docs/theory: Dominance regions) from the roots. `jump_curve`: on the curve where
    /// `T*(u_hat)` jumps the T* condition holds on one side by construction and is skipped.
    /// Returns the attacker's index of the latest entering root in `(tD1, tD2)`.
    pub(super) fn r3_with(
        &self,
        x: &Vec2,
        ta: &Roots,
        td: &Roots,
        pair: Option<Pair>,
        jump_curve: bool,
        tstar: Option<bool>,
    ) -> Option<u8> {
        if td.count != 3 || self.adr_with(ta, td, pair) {
            return None;
        }
        let n = ta.count as usize;
        let entering = (0..n).rev().find(|&i| {
            ta.is_entering(i)
                && !Self::before(ta, i, td, 0, pair)
                && Self::before(ta, i, td, 1, pair)
        })?;
        // u_hat <= u_A: x inside the attacker's disk at tD2 (an odd number of roots before)
        if (0..n).filter(|&i| Self::before(ta, i, td, 1, pair)).count() % 2 == 0 {
            return None;
        }
        let d2 = td.t[1];
        let t_star_ok = jump_curve
            || matches!(pair, Some(p) if p.k == 1) // u_hat = u_A on L, where tD2 < T*
            || tstar.unwrap_or_else(|| {
                let u = self.cl.u_hat_unclamped(x, d2).min(self.game().attacker.max_accel);
                d2 < self.game().first_internal_tangency(u)
            });
        t_star_ok.then(|| ta.index(entering))
    }

    pub(super) fn side(
        &self,
        x: &Vec2,
        ta: &Roots,
        td: &Roots,
        pair: Option<Pair>,
        tstar: Option<bool>,
    ) -> Side {
        if self.adr_with(ta, td, pair) {
            Side::Adr
        } else if self.include_r_iii && self.r3_with(x, ta, td, pair, false, tstar).is_some() {
            Side::RThree
        } else {
            Side::Capture
        }
    }

    /// Slot of the root of `r` nearest to t.
    pub(super) fn slot_near(r: &Roots, t: f64) -> usize {
        (0..r.count as usize)
            .min_by(|&a, &b| (r.t[a] - t).abs().total_cmp(&(r.t[b] - t).abs()))
            .unwrap_or(0)
    }

    /// A point of L at time t: the crossing test of docs/theory: Feasible terminal points, item 1.
    pub(super) fn status_l(
        &self,
        x: &Vec2,
        t: f64,
        ta: &Roots,
        td: &Roots,
        tstar: Option<bool>,
    ) -> Status {
        let (ta, td) = (*ta, *td);
        let (j, k) = (Self::slot_near(&ta, t), Self::slot_near(&td, t));
        let index_pair = (ta.index(j), td.index(k));
        let pair = |attacker_first| {
            Some(Pair {
                j,
                k,
                attacker_first,
            })
        };
        let s1 = self.side(x, &ta, &td, pair(true), tstar);
        let s2 = self.side(x, &ta, &td, pair(false), tstar);
        let kind = match (s1, s2) {
            (Side::Adr, Side::Capture) | (Side::Capture, Side::Adr) => Kind::Adr,
            (Side::RThree, _) | (_, Side::RThree) => Kind::Mrr,
            _ => Kind::None,
        };
        Status {
            kind,
            index_pair,
            adr_attacker_first: s1 == Side::Adr,
        }
    }

    /// The status of a point of the closure of R_III (MRR strategy, index pair `(j, 2)`),
    /// or NO (see [`Solver::r3_with`]).
    pub(super) fn r3_status(
        &self,
        x: &Vec2,
        ta: &Roots,
        td: &Roots,
        jump_curve: bool,
        tstar: Option<bool>,
    ) -> Status {
        match self.r3_with(x, ta, td, None, jump_curve, tstar) {
            Some(j) => Status {
                kind: Kind::Mrr,
                index_pair: (j, 2),
                adr_attacker_first: false,
            },
            None => NO,
        }
    }

    /// A point of the defender's B_II formed at t (`tD2 = tD3 = t`): in the closure of
    /// R_III when the R_III conditions hold in the limit from inside M_D.
    pub(super) fn status_b2(
        &self,
        x: &Vec2,
        t: f64,
        ta: &Roots,
        td: &Roots,
        tstar: Option<bool>,
    ) -> Status {
        let d1 = td.t[0];
        if !(d1 < t * (1.0 - 1e-12)) {
            return NO;
        }
        let td = Roots {
            t: [d1, t, t],
            count: 3,
        };
        self.r3_status(x, ta, &td, false, tstar)
    }

    /// A point where `T*(u_hat)` jumps, with `tD2 = t`: in the closure of R_III when the
    /// other R_III conditions hold there.
    pub(super) fn status_jump(&self, x: &Vec2, t: f64, ta: &Roots, td: &Roots) -> Status {
        if td.count != 3 || !((td.t[1] - t).abs() <= 1e-9 * t) {
            return NO; // t is not this point's leaving root
        }
        let td = Roots {
            t: [td.t[0], t, td.t[2]],
            count: 3,
        };
        self.r3_status(x, ta, &td, true, None)
    }

    pub(super) fn point(&self, c: Curve, t: f64) -> Vec2 {
        match c {
            Curve::L(b) => self.cl.l_points(t)[b],
            Curve::DefenderBii(sign) => self.cl.defender.boundary_point(t, sign),
            Curve::Jump(b) => {
                let g = self
                    .profile
                    .bump
                    .map_or(f64::NAN, |b| b.g_m(self.game().defender.max_accel));
                self.cl.l_points_with(t, g)[b]
            }
        }
    }

    pub(super) fn status(&self, c: Curve, t: f64, h: &mut Hints) -> Status {
        self.status_at(c, t, self.point(c, t), h)
    }

    /// [`Solver::status`] at `x = self.point(c, t)`, computed by the caller.
    pub(super) fn status_at(&self, c: Curve, t: f64, x: Vec2, h: &mut Hints) -> Status {
        if !self.prefilter(c, t, &x) {
            return NO;
        }
        let ta = self.cl.attacker.times(x, &mut h.attacker);
        let td = self.cl.defender.times(x, &mut h.defender);
        let st = self.status_roots(c, t, &x, &ta, &td, None);
        self.safe_filter(c, t, &x, st)
    }

    /// Whether the point x of curve c (time t) can be feasible before its roots are
    /// computed: on the defender's B_II, `u_hat <= u_A` is necessary and costs no root.
    pub(super) fn prefilter(&self, c: Curve, t: f64, x: &Vec2) -> bool {
        x.x.is_finite()
            && x.y.is_finite()
            && (!matches!(c, Curve::DefenderBii(_))
                || self.cl.u_hat_unclamped(x, t) <= self.game().attacker.max_accel * (1.0 + 1e-9))
    }

    /// The test from the roots, with the condition `tD2 < T*(u_hat)` of R_III computed
    /// (`tstar` None) or taken as given.
    pub(super) fn status_roots(
        &self,
        c: Curve,
        t: f64,
        x: &Vec2,
        ta: &Roots,
        td: &Roots,
        tstar: Option<bool>,
    ) -> Status {
        match c {
            Curve::L(_) => self.status_l(x, t, ta, td, tstar),
            Curve::DefenderBii(_) => self.status_b2(x, t, ta, td, tstar),
            Curve::Jump(_) => self.status_jump(x, t, ta, td),
        }
    }

    /// [`Solver::status_at`], and whether the answer also reads more than the
    /// configuration of the roots (docs/theory: Events along the curves): the condition
    /// `tD2 < T*(u_hat)` (the kind differs with it taken true and false) or, for the safe
    /// value, the safe paths.
    pub(super) fn status_sensitivity(
        &self,
        c: Curve,
        t: f64,
        x: Vec2,
        h: &mut Hints,
    ) -> (Status, bool) {
        if !self.prefilter(c, t, &x) {
            return (NO, self.safe);
        }
        let ta = self.cl.attacker.times(x, &mut h.attacker);
        let td = self.cl.defender.times(x, &mut h.defender);
        let st = self.status_roots(c, t, &x, &ta, &td, None);
        (self.safe_filter(c, t, &x, st), self.sensitive(c))
    }

    /// Whether the test on curve `c` reads more than the ADR's events on L, which the
    /// event search covers (see [`Solver::runs`]): R_III, the safe paths, the other
    /// curves. Such pieces are decided by the test at their ends and bisection.
    pub(super) fn sensitive(&self, c: Curve) -> bool {
        self.safe || self.include_r_iii || !matches!(c, Curve::L(_))
    }

    /// For the safe value: the status where the point is reached along a certified-safe
    /// path, NO elsewhere.
    pub(super) fn safe_filter(&self, c: Curve, t: f64, x: &Vec2, st: Status) -> Status {
        let x = *x;
        if !self.safe || st.kind == Kind::None {
            return st;
        }
        let safe = match st.kind {
            // the ADR side is R_I (not only R_II): the closure of R_I
            Kind::Adr => self.r_i_nearby(&x, t, st.adr_attacker_first),
            _ => self.safe_path(&x, t, self.mrr_thrust(c, &x, t)),
        };
        if safe {
            st
        } else {
            NO
        }
    }

    /// The attacker's thrust of the MRR strategy at the point x of curve c (time t).
    pub(super) fn mrr_thrust(&self, c: Curve, x: &Vec2, t: f64) -> f64 {
        let g = self.game();
        match c {
            Curve::L(_) => g.attacker.max_accel,
            Curve::Jump(_) => self
                .profile
                .bump
                .map_or(g.attacker.max_accel, |b| b.g_m(g.defender.max_accel)),
            Curve::DefenderBii(_) => self.cl.u_hat_unclamped(x, t).min(g.attacker.max_accel),
        }
    }

    pub(super) fn dist_of(&self, x: &Vec2) -> f64 {
        let d = (x - self.target).norm();
        if d.is_nan() {
            f64::INFINITY
        } else {
            d
        }
    }
}
