//! The search along the curves: their pieces, the certified event zones along L, the
//! feasible runs between events, and the candidates nearest to the target
//! (docs/theory: Events along the curves).

use super::*;

impl Solver {
    /// Minimum of `f` on [a, b] by Brent's method (golden section with parabolic steps, as
    /// in `fminbound`), to 1e-9 relative in t: at an interior minimum the value is then
    /// exact to rounding. The end points themselves are kept by the caller when lower.
    pub(super) fn brent(f: impl Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
        const C: f64 = 0.381_966_011_250_105_1; // (3 - sqrt 5) / 2
        let (mut a, mut b) = (a, b);
        let mut x = a + C * (b - a);
        let (mut w, mut v) = (x, x);
        let mut fx = f(x);
        let (mut fw, mut fv) = (fx, fx);
        let (mut d, mut e): (f64, f64) = (0.0, 0.0);
        for _ in 0..100 {
            let xm = 0.5 * (a + b);
            let tol1 = 1e-9 * x.abs() + 1e-300;
            let tol2 = 2.0 * tol1;
            if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
                break;
            }
            let mut golden = true;
            if e.abs() > tol1 {
                // parabola through x, w, v
                let r = (x - w) * (fx - fv);
                let q0 = (x - v) * (fx - fw);
                let mut p = (x - v) * q0 - (x - w) * r;
                let mut q = 2.0 * (q0 - r);
                if q > 0.0 {
                    p = -p;
                }
                q = q.abs();
                let etemp = e;
                if p.abs() < (0.5 * q * etemp).abs() && p > q * (a - x) && p < q * (b - x) {
                    e = d;
                    d = p / q;
                    let u = x + d;
                    if u - a < tol2 || b - u < tol2 {
                        d = if xm >= x { tol1 } else { -tol1 };
                    }
                    golden = false;
                }
            }
            if golden {
                e = if x >= xm { a - x } else { b - x };
                d = C * e;
            }
            let u = if d.abs() >= tol1 {
                x + d
            } else {
                x + if d > 0.0 { tol1 } else { -tol1 }
            };
            let fu = f(u);
            if fu <= fx {
                if u >= x {
                    a = x;
                } else {
                    b = x;
                }
                (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
            } else {
                if u < x {
                    a = u;
                } else {
                    b = u;
                }
                if fu <= fw || w == x {
                    (v, fv, w, fw) = (w, fw, u, fu);
                } else if fu <= fv || v == x || v == w {
                    (v, fv) = (u, fu);
                }
            }
        }
        (x, fx)
    }

    /// Samples `curve` on `[t0, t1]` (denser towards both ends, where L starts and ends
    /// at tangencies). The samples only seed the search: every interval between two of
    /// them is searched for events (docs/theory: Events along the curves).
    pub(super) fn track(&self, curve: Curve, t0: f64, t1: f64, n: usize, out: &mut Vec<Track>) {
        if !(t1 > t0) {
            return;
        }
        let mut ts: Vec<f64> = (0..n)
            .map(|i| match i {
                0 => t0,
                _ if i == n - 1 => t1,
                _ => {
                    let s = 0.5 - 0.5 * (std::f64::consts::PI * i as f64 / (n - 1) as f64).cos();
                    t0 + (t1 - t0) * s
                }
            })
            .collect();
        // every curve ends where it is singular (a tangency of the isochrones, a cusp or
        // the barrier point: the point moves like a square root of the time there), so the
        // first and last intervals get geometric seeds towards their ends: each event
        // search then works on an interval over which the enclosure of the points is tight
        if n >= 3 {
            let (w0, w1) = (ts[1] - t0, t1 - ts[n - 2]);
            let mut head: Vec<f64> = (1..=END_SEEDS)
                .rev()
                .map(|k| t0 + w0 * 0.25f64.powi(k as i32))
                .collect();
            let tail: Vec<f64> = (1..=END_SEEDS)
                .map(|k| t1 - w1 * 0.25f64.powi(k as i32))
                .collect();
            head.retain(|&t| t > t0 && t < ts[1]);
            let mut all = Vec::with_capacity(n + 2 * END_SEEDS);
            all.push(t0);
            all.extend(head);
            all.extend_from_slice(&ts[1..n - 1]);
            all.extend(tail.into_iter().filter(|&t| t > ts[n - 2] && t < t1));
            all.push(t1);
            ts = all;
        }
        out.push(Track {
            curve,
            ts,
            hints: Hints::default(),
        });
    }

    /// The enclosure shape and the players' roles of a curve for the event search.
    pub(super) fn tracer(&self, curve: Curve) -> Tracer<'_> {
        let g = self.game();
        let fa = Family::of(&g.attacker, g.mu);
        let fd = Family::of(&g.defender, g.mu);
        let side = |b: usize| if b == 0 { 1.0 } else { -1.0 };
        let (shape, own_a, own_d, d_alone) = match curve {
            Curve::L(b) => (
                Shape::Intersections {
                    u: g.attacker.max_accel,
                    sign: side(b),
                },
                1,
                1,
                false,
            ),
            Curve::DefenderBii(sign) => (Shape::Boundary { sign }, 0, 2, true),
            Curve::Jump(b) => (
                Shape::Intersections {
                    u: self.jump_thrust(),
                    sign: side(b),
                },
                0,
                1,
                true,
            ),
        };
        Tracer {
            pair: &self.pair,
            shape,
            roles: [
                Role {
                    family: fa,
                    own: own_a,
                    alone: true,
                },
                Role {
                    family: fd,
                    own: own_d,
                    alone: d_alone,
                },
            ],
            top: self.cl.t_star,
            t_res: ZONE_T_RES,
            x_res: ZONE_X_RES * self.scale,
            v_res: ZONE_V_RES * self.scale,
            budget: ZONE_BUDGET,
        }
    }

    /// The attacker's thrust along the jump curve (`g_m`).
    pub(super) fn jump_thrust(&self) -> f64 {
        self.profile
            .bump
            .map_or(f64::NAN, |b| b.g_m(self.game().defender.max_accel))
    }

    /// A certified lower bound of the distance to the target over the points of the
    /// interval `[ts[i], ts[i + 1]]` of a track, from the circles they lie on: a point of
    /// L at t is on both players' isochrones (the attacker's with the curve's thrust), a
    /// point of the defender's B_II on the defender's. The centre `x0 + v0 phi1(t)` moves
    /// along a segment and the radius `u phi2(t)` grows, so the distance is at least
    /// `dist(target, segment) - r(t1)` and `r(t0) - max distance to the segment`.
    pub(super) fn ring_bound(&self, curve: Curve, t0: f64, t1: f64) -> f64 {
        let g = self.game();
        let (p0, p1) = (phi(g.mu, t0), phi(g.mu, t1));
        let ring = |pl: &Player, u: f64| {
            let (c0, c1) = (
                pl.position + pl.velocity * p0.phi1,
                pl.position + pl.velocity * p1.phi1,
            );
            let d = c1 - c0;
            let dd = d.norm_squared();
            let s = if dd > 0.0 {
                ((self.target - c0).dot(&d) / dd).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let dmin = (c0 + d * s - self.target).norm();
            let dmax = (c0 - self.target).norm().max((c1 - self.target).norm());
            let (r0, r1) = (u * p0.phi2, u * p1.phi2);
            (dmin - r1).max(r0 - dmax)
        };
        let lb =
            match curve {
                Curve::L(_) => ring(&g.attacker, g.attacker.max_accel)
                    .max(ring(&g.defender, g.defender.max_accel)),
                Curve::Jump(_) => ring(&g.attacker, self.jump_thrust())
                    .max(ring(&g.defender, g.defender.max_accel)),
                Curve::DefenderBii(_) => ring(&g.defender, g.defender.max_accel),
            };
        // a margin for the rounding of the few operations above
        let lb = lb - 1e-13 * (self.scale + self.target.norm() + lb.abs());
        if lb > 0.0 {
            lb
        } else {
            0.0
        }
    }

    /// The feasible runs of the interval `[ts[i], ts[i + 1]]` of a track, ascending:
    /// `(t0, t1, kind)`. The interval is cut at the event zones of [`Tracer::zones`];
    /// between them the configuration of the roots is constant and the test is evaluated
    /// once, inside. Where the test also reads `tD2 < T*(u_hat)` or the safe paths (see
    /// [`Solver::status_sensitivity`]), the piece is split further by the test at its
    /// ends and bisection where it changes. Returns whether the event search was complete.
    pub(super) fn runs(&self, tr: &mut Track, i: usize, out: &mut Vec<(f64, f64, Kind)>) -> bool {
        let curve = tr.curve;
        let (ta, tb) = (tr.ts[i], tr.ts[i + 1]);
        let z = match curve {
            Curve::L(_) => self.tracer(curve).zones(ta, tb),
            // the defender's B_II and the jump curve: by the test at the ends (see above)
            _ => Zones {
                complete: true,
                ..Zones::default()
            },
        };
        // pieces between the zones, and the zones decided by the test at their ends: the
        // simple ones (at most one event inside, so the ends and bisection on the test
        // decide them) and those the budget left wide: (start, end, by the ends)
        // (start, end, by the ends, simple)
        let mut cuts: Vec<(f64, f64, bool, bool)> = Vec::with_capacity(2 * z.zones.len() + 1);
        let mut lo = ta;
        for (k, &(z0, z1)) in z.zones.iter().enumerate() {
            cuts.push((lo, z0.max(lo), false, false));
            let hi = z1.min(tb).max(lo);
            let wide = z.simple[k]
                || self
                    .pair
                    .enclose(self.tracer(curve).shape, z0.max(lo), hi)
                    .is_some_and(|x| !(x.x.width().max(x.y.width()) <= ZONE_V_RES * self.scale));
            if wide && hi > z0.max(lo) {
                cuts.push((z0.max(lo), hi, true, z.simple[k]));
            }
            lo = hi;
        }
        cuts.push((lo, tb, false, false));
        let mut pieces: Vec<(f64, f64, Kind, bool)> = Vec::with_capacity(cuts.len() + 2);
        // the test at the last end evaluated (simple zones follow each other)
        let mut last: Option<(f64, Kind)> = None;
        let sensitive = self.sensitive(curve);
        for (n, &(s0, s1, wide, simple)) in cuts.iter().enumerate() {
            if !(s1 > s0) {
                continue;
            }
            let joined = n > 0;
            if simple && !sensitive {
                // one change at most inside: the ends decide, bisection finds it
                let k0 = match last {
                    Some((t, k)) if t == s0 => k,
                    _ => self.status(curve, s0, &mut tr.hints).kind,
                };
                let k1 = self.status(curve, s1, &mut tr.hints).kind;
                last = Some((s1, k1));
                self.split_by_ends(
                    curve,
                    (s0, k0),
                    (s1, k1),
                    joined,
                    &mut pieces,
                    &mut tr.hints,
                );
                continue;
            }
            let mid = 0.5 * (s0 + s1);
            let (st, sensitive) =
                self.status_sensitivity(curve, mid, self.point(curve, mid), &mut tr.hints);
            if !sensitive && !wide {
                pieces.push((s0, s1, st.kind, joined));
                continue;
            }
            let k0 = self.status(curve, s0, &mut tr.hints).kind;
            let k1 = self.status(curve, s1, &mut tr.hints).kind;
            self.split_by_ends(
                curve,
                (s0, k0),
                (mid, st.kind),
                joined,
                &mut pieces,
                &mut tr.hints,
            );
            self.split_by_ends(
                curve,
                (mid, st.kind),
                (s1, k1),
                true,
                &mut pieces,
                &mut tr.hints,
            );
        }
        // a feasible point inside a zone between two pieces of other kinds (an isolated
        // point of the feasible set, or a zone the budget left) is a run of its own
        for (k, &(z0, z1)) in z.zones.iter().enumerate() {
            if z.simple[k] {
                continue; // decided by its ends above
            }
            let zm = 0.5 * (z0 + z1);
            let kind = self.status(curve, zm, &mut tr.hints).kind;
            if kind == Kind::None {
                continue;
            }
            let at = pieces.partition_point(|p| p.1 <= zm);
            let before = at.checked_sub(1).map(|k| pieces[k].2);
            let after = pieces.get(at).map(|p| p.2);
            if before != Some(kind) && after != Some(kind) {
                pieces.insert(at, (zm, zm, kind, false));
                if let Some(p) = pieces.get_mut(at + 1) {
                    p.3 = false;
                }
            }
        }
        // maximal runs of one feasible kind: neighbours joined through a zone merge
        let n0 = out.len();
        let mut open = false;
        for (s0, s1, kind, joined) in pieces {
            if kind == Kind::None {
                open = false;
                continue;
            }
            match out[n0..].last_mut() {
                Some(last) if open && joined && last.2 == kind => last.1 = s1,
                _ => out.push((s0, s1, kind)),
            }
            open = true;
        }
        z.complete
    }

    /// The pieces of `[a, b]` from the test at both ends (the fallback of
    /// [`Solver::runs`]): one piece where they agree, else the feasible part at each end,
    /// found by bisection on the test.
    pub(super) fn split_by_ends(
        &self,
        curve: Curve,
        (a, ka): (f64, Kind),
        (b, kb): (f64, Kind),
        joined: bool,
        out: &mut Vec<(f64, f64, Kind, bool)>,
        h: &mut Hints,
    ) {
        if ka == kb {
            out.push((a, b, ka, joined));
            return;
        }
        let ea = if ka != Kind::None {
            self.transition(curve, a, b, ka, h)
        } else {
            a
        };
        out.push((a, ea, ka, joined));
        out.push((ea, b, Kind::None, false));
        if kb != Kind::None {
            let eb = self.transition(curve, b, a, kb, h);
            out.push((eb, b, kb, false));
        }
    }

    /// The candidates of the interval `[ts[i], ts[i + 1]]` of a track: on each feasible run
    /// of [`Solver::runs`], its two ends (the corners, where another boundary curve meets
    /// this one) and the refined minimum of the distance inside (Brent).
    pub(super) fn interval_candidates(
        &self,
        tr: &mut Track,
        i: usize,
        out: &mut Vec<Candidate>,
    ) -> bool {
        let curve = tr.curve;
        let mut runs = Vec::with_capacity(4);
        let complete = self.runs(tr, i, &mut runs);
        let dist = |t: f64| self.dist_of(&self.point(curve, t));
        let (ta, tb, last) = (tr.ts[i], tr.ts[i + 1], tr.ts.len() - 1);
        let seam = |t: f64| (t == ta && i > 0) || (t == tb && i + 1 < last);
        let push = |t: f64, kind: Kind, out: &mut Vec<Candidate>| {
            let point = self.point(curve, t);
            out.push(Candidate {
                point,
                time: t,
                dist: self.dist_of(&point),
                kind,
                curve,
                seam: seam(t),
            })
        };
        for (r0, r1, kind) in runs {
            let (d0, d1) = (dist(r0), dist(r1));
            let t = if r1 > r0 {
                let (tg, dg) = Self::brent(dist, r0, r1);
                if dg < d0.min(d1) {
                    tg
                } else if d0 <= d1 {
                    r0
                } else {
                    r1
                }
            } else {
                r0
            };
            push(t, kind, out);
        }
        complete
    }
}
