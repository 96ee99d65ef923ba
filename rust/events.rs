//! Certified events along the solver's curves (docs/theory: Events along the curves).
//!
//! A point of a traced curve (L, the defender's B_II, the curve where `T*(u_hat)` jumps)
//! at time t is feasible or not by a test that reads only the *configuration* of the two
//! players' roots at the point below `T*`: how many there are, in which order, which of
//! them is the curve's own root, and on which side of `T*` each lies. With x(t) the
//! point, the roots are the zero set of `F_P(sigma; x(t))` (P = A, D) in the rectangle
//! `[t0, t1] x [0, T*]` of the (t, sigma) plane; the curve's own root is the diagonal
//! `sigma = t` (simple for both players on L, double for the defender on its B_II, simple
//! for the defender on the jump curve). The configuration can change only where
//!
//! * a strand of zeros folds (`F = dF/dsigma = 0`: a pair of roots is born or dies, the
//!   point crosses that player's B_I or B_II),
//! * a strand of one player meets a strand of the other (`F_A = F_D = 0`: the order of an
//!   attacker root and a defender root flips, the point is on L at another time),
//! * a strand meets the diagonal (another root equals the curve's own root), or
//! * a strand crosses `sigma = T*`.
//!
//! [`Tracer::zones`] covers the rectangle by boxes and proves, box by box with interval
//! arithmetic, that none of these happens inside: a box is *clean* when neither player
//! has a zero in it (away from the diagonal `F` excludes 0; near it the divided
//! difference `F / (sigma - t)^m`, enclosed by `d^m F / dsigma^m / m!` over the hull of
//! the box, excludes 0), or when only one player's zeros can be in it, that player's
//! `dF/dsigma` excludes 0 there (its zeros form graphs sigma(t): no fold), the other
//! player's `F` has one sign, the box is off the diagonal and, at the top, `F(T*)`
//! excludes 0. Boxes that are not clean are split; what is left unresolved when the time
//! interval is below the resolution is an event zone. Between zones the configuration,
//! and with it the test, is constant: no sampling decides it.
//!
//! A time interval whose unresolved boxes, taken as one box (where they touch), hold at
//! most one event by a proof is a *simple* zone of any width, and the search stops there.
//! No strand that matters alone crosses the top in the box (`F(T*)` excludes 0) and
//! either, off the diagonal,
//!
//! * both players' zeros may be in it: the strands that matter alone cannot fold
//!   (`dF/dsigma` excludes 0) and the Jacobian of `(F_A, F_D)` in `(sigma, t)`, with
//!   `dF/dt = dF/dx . x' = -2 c . x'`, is regular on the box (its determinant, enclosed
//!   from the entries' enclosures, excludes 0, so every matrix of their hull is regular);
//!   by the mean value theorem row by row the map is then one-to-one on the box, and the
//!   two players' zeros meet at most once; or
//! * one player's zeros only: `d2F/dsigma2` excludes 0 and `dF/dt` excludes 0. At each t,
//!   `F` is strictly convex (or concave) in sigma, so a fold is where its extremum over
//!   the box is 0; `F` is strictly monotone in t at every sigma, so that extremum is
//!   strictly monotone in t and is 0 at most once; or
//! * near the diagonal, one player's zeros only, with `d2F/dsigma2` excluding 0 over the
//!   hull of the box and the interval (two zeros there at most with multiplicity, one the
//!   own root: no fold); the box is clean where the own root's slope `s(t) =
//!   dF/dsigma(t; x(t))` excludes 0 (no other zero meets the diagonal), and holds one
//!   event at most where `s' = d2F/dsigma2 - 2 e^{-mu t} v0 . x'` excludes 0.
//!
//! The configuration then changes at most once inside the zone: the test at the zone's
//! ends decides whether it does, and bisection on the test finds where.
//!
//! Interval arithmetic rounds outwards by one or two ulps per operation (the basic
//! operations are correctly rounded); the kinematics at the ends of an interval (phi1 and phi2 are
//! increasing, the decay decreasing) are widened by a relative 1e-14, far above their
//! few-ulp error.

use crate::kinematics::{grow, phi, Phi, Player, Vec2};

/// A closed interval `[lo, hi]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iv {
    pub lo: f64,
    pub hi: f64,
}

/// A float above x by one or two ulps (x itself for NaN and +inf): for finite x,
/// `|x| 2^-52` (exact, a power-of-two scaling) is at least one ulp of x, and the smallest
/// subnormal covers 0 and the subnormals, so the rounded sum is at least the next float.
#[inline]
fn up(x: f64) -> f64 {
    if x.is_finite() {
        x + (x.abs() * f64::EPSILON + f64::from_bits(1))
    } else if x == f64::NEG_INFINITY {
        -f64::MAX
    } else {
        x
    }
}
/// The next float below x.
#[inline]
fn down(x: f64) -> f64 {
    -up(-x)
}

#[allow(clippy::should_implement_trait)]
impl Iv {
    #[inline]
    pub fn new(lo: f64, hi: f64) -> Iv {
        Iv { lo, hi }
    }
    #[inline]
    pub fn point(x: f64) -> Iv {
        Iv { lo: x, hi: x }
    }
    /// Whether 0 lies outside (NaN ends count as holding 0).
    #[inline]
    pub fn excludes_zero(self) -> bool {
        self.lo > 0.0 || self.hi < 0.0
    }
    #[inline]
    pub fn add(self, o: Iv) -> Iv {
        Iv::new(down(self.lo + o.lo), up(self.hi + o.hi))
    }
    #[inline]
    pub fn sub(self, o: Iv) -> Iv {
        Iv::new(down(self.lo - o.hi), up(self.hi - o.lo))
    }
    #[inline]
    pub fn add_f(self, c: f64) -> Iv {
        Iv::new(down(self.lo + c), up(self.hi + c))
    }
    #[inline]
    pub fn scale(self, c: f64) -> Iv {
        if c >= 0.0 {
            Iv::new(down(self.lo * c), up(self.hi * c))
        } else {
            Iv::new(down(self.hi * c), up(self.lo * c))
        }
    }
    #[inline]
    pub fn mul(self, o: Iv) -> Iv {
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        let (mut lo, mut hi) = (p[0], p[0]);
        for v in &p[1..] {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        if p.iter().any(|v| v.is_nan()) {
            return Iv::new(f64::NEG_INFINITY, f64::INFINITY);
        }
        Iv::new(down(lo), up(hi))
    }
    #[inline]
    pub fn sqr(self) -> Iv {
        let (a, b) = (self.lo.abs(), self.hi.abs());
        let hi = up(a.max(b) * a.max(b));
        if self.lo <= 0.0 && self.hi >= 0.0 {
            Iv::new(0.0, hi)
        } else {
            Iv::new(down(a.min(b) * a.min(b)).max(0.0), hi)
        }
    }
    /// Square root of the non-negative part (empty parts clipped at 0).
    #[inline]
    pub fn sqrt(self) -> Iv {
        Iv::new(
            down(self.lo.max(0.0).sqrt()).max(0.0),
            up(self.hi.max(0.0).sqrt()),
        )
    }
    /// `self / o` for `o` of one sign; the whole line otherwise.
    #[inline]
    pub fn div(self, o: Iv) -> Iv {
        if !o.excludes_zero() {
            return Iv::new(f64::NEG_INFINITY, f64::INFINITY);
        }
        let r = Iv::new(down(1.0 / o.hi), up(1.0 / o.lo));
        self.mul(r)
    }
    #[inline]
    pub fn hull(self, o: Iv) -> Iv {
        Iv::new(self.lo.min(o.lo), self.hi.max(o.hi))
    }
    #[inline]
    pub fn width(self) -> f64 {
        self.hi - self.lo
    }
}

/// What the box checks of one time interval share (see [`Pair::local`]).
#[derive(Clone, Copy, Debug)]
pub struct Local {
    pub slopes: [Option<Iv>; 2],
    /// An enclosure of `x'(t)` over the interval.
    pub velocity: Option<IvVec>,
    /// An enclosure of the point at the middle time `t_m`.
    pub mid: Option<IvVec>,
    /// `[t0 - t_m, t1 - t_m]`.
    pub dt: Iv,
}

/// An interval vector (a box in the plane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IvVec {
    pub x: Iv,
    pub y: Iv,
}

impl IvVec {
    #[inline]
    pub fn point(v: &Vec2) -> IvVec {
        IvVec {
            x: Iv::point(v.x),
            y: Iv::point(v.y),
        }
    }
    #[inline]
    fn add(self, o: IvVec) -> IvVec {
        IvVec {
            x: self.x.add(o.x),
            y: self.y.add(o.y),
        }
    }
    #[inline]
    fn sub(self, o: IvVec) -> IvVec {
        IvVec {
            x: self.x.sub(o.x),
            y: self.y.sub(o.y),
        }
    }
    /// `v * s` for a point vector v and an interval scalar s.
    #[inline]
    fn of(v: &Vec2, s: Iv) -> IvVec {
        IvVec {
            x: s.scale(v.x),
            y: s.scale(v.y),
        }
    }
    #[inline]
    fn times(self, s: Iv) -> IvVec {
        IvVec {
            x: self.x.mul(s),
            y: self.y.mul(s),
        }
    }
    /// `self / r` for a scalar interval r.
    #[inline]
    fn over(self, r: Iv) -> IvVec {
        IvVec {
            x: self.x.div(r),
            y: self.y.div(r),
        }
    }
    /// The vector turned by a quarter turn counter-clockwise.
    #[inline]
    fn perp(self) -> IvVec {
        IvVec {
            x: Iv::new(-self.y.hi, -self.y.lo),
            y: self.x,
        }
    }
    #[inline]
    fn dot(self, o: IvVec) -> Iv {
        self.x.mul(o.x).add(self.y.mul(o.y))
    }
    #[inline]
    fn dot_f(self, v: &Vec2) -> Iv {
        self.x.scale(v.x).add(self.y.scale(v.y))
    }
    #[inline]
    fn norm_sq(self) -> Iv {
        self.x.sqr().add(self.y.sqr())
    }
    /// The distance from `p` to the box (0 inside).
    pub fn distance_lower(&self, p: &Vec2) -> f64 {
        let gap = |iv: Iv, c: f64| {
            if c < iv.lo {
                iv.lo - c
            } else if c > iv.hi {
                c - iv.hi
            } else {
                0.0
            }
        };
        let (gx, gy) = (gap(self.x, p.x), gap(self.y, p.y));
        let d = (gx * gx + gy * gy).sqrt();
        if d.is_nan() {
            0.0
        } else {
            down(down(d)).max(0.0)
        }
    }
    pub fn is_finite(&self) -> bool {
        self.x.lo.is_finite()
            && self.x.hi.is_finite()
            && self.y.lo.is_finite()
            && self.y.hi.is_finite()
    }
}

/// The intersection of two enclosures of one quantity.
#[inline]
fn meet(a: Iv, b: Iv) -> Iv {
    Iv::new(a.lo.max(b.lo), a.hi.min(b.hi))
}

/// Relative widening of the kinematics at an interval's ends.
const PHI_WIDEN: f64 = 1e-14;

/// Enclosures of `exp(-mu t)`, `phi1` and `phi2` over `[t0, t1]` (`0 <= t0 <= t1`).
#[derive(Clone, Copy, Debug)]
pub struct PhiIv {
    pub decay: Iv,
    pub phi1: Iv,
    pub phi2: Iv,
}

fn widen_pos(lo: f64, hi: f64) -> Iv {
    Iv::new(
        down((lo * (1.0 - PHI_WIDEN)).max(0.0)),
        up(hi * (1.0 + PHI_WIDEN)),
    )
}

pub fn phi_iv(mu: f64, t0: f64, t1: f64) -> PhiIv {
    phi_span(&phi(mu, t0), &phi(mu, t1))
}

/// [`phi_iv`] from the kinematics at the interval's two ends.
fn phi_span(a: &Phi, b: &Phi) -> PhiIv {
    PhiIv {
        decay: widen_pos(b.decay, a.decay).meet_unit(),
        phi1: widen_pos(a.phi1, b.phi1),
        phi2: widen_pos(a.phi2, b.phi2),
    }
}

impl Iv {
    /// The decay lies in `[0, 1]`.
    fn meet_unit(self) -> Iv {
        Iv::new(self.lo, self.hi.min(1.0))
    }
}

/// `c = x0 - x + v0 phi1(sigma)` of one family over a box, and at the middle point.
#[derive(Clone, Copy, Debug)]
struct Centres {
    c: IvVec,
    mid: Option<IvVec>,
}

/// One player's root family at a box of points: `F`, `dF/dsigma` and `d2F/dsigma2` of
/// `F(sigma; x) = |x0 - x + v0 phi1(sigma)|^2 - (u phi2(sigma))^2`.
#[derive(Clone, Copy, Debug)]
pub struct Family {
    pub x0: Vec2,
    pub v0: Vec2,
    pub k: f64,
    pub mu: f64,
}

impl Family {
    pub fn of(p: &Player, mu: f64) -> Family {
        Family {
            x0: p.position,
            v0: p.velocity,
            k: p.max_accel,
            mu,
        }
    }

    #[inline]
    fn c(&self, xs: &IvVec, p: &PhiIv) -> IvVec {
        IvVec::point(&self.x0)
            .sub(*xs)
            .add(IvVec::of(&self.v0, p.phi1))
    }

    /// `c` over the box of points and at the curve's middle point (see [`Local`]),
    /// computed once for every quantity of the box.
    #[inline]
    fn centres(&self, xs: &IvVec, p: &PhiIv, loc: &Local) -> Centres {
        Centres {
            c: self.c(xs, p),
            mid: loc.mid.map(|xm| self.c(&xm, p)),
        }
    }

    /// `F = |c|^2 - (k phi2)^2` from `c`.
    #[inline]
    fn f_at(&self, c: &IvVec, p: &PhiIv) -> Iv {
        c.norm_sq().sub(p.phi2.scale(self.k).sqr())
    }

    #[inline]
    pub fn f(&self, xs: &IvVec, p: &PhiIv) -> Iv {
        self.f_at(&self.c(xs, p), p)
    }

    /// `F` over the box by the centred form along the curve where the local data allow
    /// (`F(sigma; x_m) - 2 (t - t_m) c . x'`, `dF/dx = -2 c`), intersected with the plain
    /// enclosure.
    #[inline]
    pub fn f_c(&self, xs: &IvVec, p: &PhiIv, loc: &Local) -> Iv {
        self.f_cc(&self.centres(xs, p, loc), p, loc)
    }

    #[inline]
    fn f_cc(&self, cs: &Centres, p: &PhiIv, loc: &Local) -> Iv {
        let plain = self.f_at(&cs.c, p);
        match (cs.mid, loc.velocity) {
            (Some(cm), Some(v)) => meet(
                plain,
                self.f_at(&cm, p).add(cs.c.dot(v).scale(-2.0).mul(loc.dt)),
            ),
            _ => plain,
        }
    }

    /// `dF/dsigma` by the centred form along the curve (`d/dx = -2 v0 e^{-mu sigma}`).
    #[inline]
    pub fn fs_c(&self, xs: &IvVec, p: &PhiIv, loc: &Local) -> Iv {
        self.fs_cc(&self.centres(xs, p, loc), p, loc)
    }

    #[inline]
    fn fs_cc(&self, cs: &Centres, p: &PhiIv, loc: &Local) -> Iv {
        let plain = self.fs_at(&cs.c, p);
        match (cs.mid, loc.velocity) {
            (Some(cm), Some(v)) => {
                let dfdt = v.dot_f(&self.v0).mul(p.decay).scale(-2.0);
                meet(plain, self.fs_at(&cm, p).add(dfdt.mul(loc.dt)))
            }
            _ => plain,
        }
    }

    /// `dF/dsigma = 2 (c . v0) e^{-mu sigma} - 2 k^2 phi2 phi1`.
    #[inline]
    pub fn fs(&self, xs: &IvVec, p: &PhiIv) -> Iv {
        self.fs_at(&self.c(xs, p), p)
    }

    #[inline]
    fn fs_at(&self, c: &IvVec, p: &PhiIv) -> Iv {
        let cv = c.dot_f(&self.v0);
        cv.mul(p.decay)
            .sub(p.phi2.mul(p.phi1).scale(self.k * self.k))
            .scale(2.0)
    }

    /// `d2F/dsigma2 = 2 |v0|^2 e^{-2 mu sigma} - 2 mu (c . v0) e^{-mu sigma}
    /// - 2 k^2 (phi1^2 + phi2 e^{-mu sigma})`.
    #[inline]
    pub fn fss(&self, xs: &IvVec, p: &PhiIv) -> Iv {
        self.fss_at(&self.c(xs, p), p)
    }

    #[inline]
    fn fss_at(&self, c: &IvVec, p: &PhiIv) -> Iv {
        let cv = c.dot_f(&self.v0);
        p.decay
            .sqr()
            .scale(self.v0.norm_squared())
            .sub(cv.mul(p.decay).scale(self.mu))
            .sub(p.phi1.sqr().add(p.phi2.mul(p.decay)).scale(self.k * self.k))
            .scale(2.0)
    }

    /// `d3F/dsigma3 = -6 mu |v0|^2 e^{-2 mu sigma} + 2 mu^2 (c . v0) e^{-mu sigma}
    /// - 2 k^2 e^{-mu sigma} (3 phi1 - mu phi2)`.
    #[inline]
    pub fn fsss(&self, xs: &IvVec, p: &PhiIv) -> Iv {
        let c = self.c(xs, p);
        let cv = c.dot_f(&self.v0);
        let mu = self.mu;
        p.decay
            .sqr()
            .scale(-6.0 * mu * self.v0.norm_squared())
            .add(cv.mul(p.decay).scale(2.0 * mu * mu))
            .sub(
                p.decay
                    .mul(p.phi1.scale(3.0).sub(p.phi2.scale(mu)))
                    .scale(2.0 * self.k * self.k),
            )
    }

    /// The m-th derivative divided by m! (m = 1, 2, 3).
    #[inline]
    fn taylor(&self, m: u8, xs: &IvVec, p: &PhiIv) -> Iv {
        match m {
            1 => self.fs(xs, p),
            2 => self.fss(xs, p).scale(0.5),
            _ => self.fsss(xs, p).scale(1.0 / 6.0),
        }
    }

    /// An enclosure of `F(sigma; x(t)) / (sigma - t)^m` for sigma in `s`, t in `t`, x(t)
    /// in `xs`, where `t` is a root of multiplicity m of the point's own family (the
    /// curve's own root): the intersection of two Taylor forms with remainder, the m-th
    /// derivative over the hull of `s` and `t`, and the m-th derivative at the root plus
    /// `(sigma - t)` times the next one over the hull.
    #[allow(clippy::too_many_arguments)]
    fn divided(
        &self,
        m: u8,
        xs: &IvVec,
        s: Iv,
        t: Iv,
        pt: &PhiIv,
        hull: &PhiIv,
        own: Option<Iv>,
    ) -> Iv {
        let a = self.taylor(m, xs, hull);
        let at_root = match own {
            Some(o) if m == 1 => {
                let n = self.taylor(m, xs, pt);
                Iv::new(o.lo.max(n.lo), o.hi.min(n.hi))
            }
            _ => self.taylor(m, xs, pt),
        };
        let b = at_root.add(self.taylor(m + 1, xs, hull).mul(s.sub(t)));
        Iv::new(a.lo.max(b.lo), a.hi.min(b.hi))
    }
}

/// The kinds of traced curve, as the enclosures need them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Intersections of the attacker's isochrone with thrust `u` and the defender's
    /// full-thrust isochrone, branch +1 (left of the line from c_A to c_D) or -1.
    Intersections { u: f64, sign: f64 },
    /// The defender's MRR boundary, branch sign +1 / -1 (its eq. boundary).
    Boundary { sign: f64 },
}

/// The geometry the enclosures need: the two players and the damping.
#[derive(Clone, Copy, Debug)]
pub struct Pair {
    pub attacker: Player,
    pub defender: Player,
    pub mu: f64,
}

impl Pair {
    /// An enclosure of the curve's points for t in `[t0, t1]`; None where the curve has
    /// no point there (the circles do not meet).
    /// Enclosures of `dF/dsigma` of each player's family at its own root, `F'_P(t; x(t))`
    /// for t in `[t0, t1]`, on the isochrone intersections (None where the curve's own
    /// root is not that player's full-thrust root). Written as `-2 r (e . v0 e^{-mu t} + u
    /// phi1)` with the unit vector `e` from the player's centre to the point taken from
    /// the triangle of the two centres and the point (`e_A = (a u + h n) / r_A`, `e_D =
    /// (-(d - a) u + h n) / r_D`), not from the point's enclosure less the centre's: the
    /// dependence on t is then not counted twice.
    pub fn own_slopes(&self, shape: Shape, t0: f64, t1: f64) -> [Option<Iv>; 2] {
        self.local(shape, t0, t1).slopes
    }

    /// What the box checks of one time interval `[t0, t1]` share: the own-root slopes
    /// ([`Pair::own_slopes`]) and, on the isochrone intersections, an enclosure of the
    /// curve's velocity `x'(t)` and of the point at the middle, for the centred forms
    /// `F(sigma; x(t)) in F(sigma; x(t_m)) + (t - t_m) dF/dx . x'` (see [`Family::f_c`]).
    /// With `x = c_A + r_A e_A` and `e_A` turning at the rate `theta'`, the constraint
    /// `|x - c_D| = r_D` gives `theta' = (r_D' - e_D . (c_A' - c_D' + r_A' e_A)) / (r_A e_D .
    /// e_A^perp)` and `x' = c_A' + r_A' e_A + r_A theta' e_A^perp`.
    pub fn local(&self, shape: Shape, t0: f64, t1: f64) -> Local {
        let none = Local {
            slopes: [None, None],
            velocity: None,
            mid: None,
            dt: Iv::point(0.0),
        };
        let Shape::Intersections { u, sign } = shape else {
            return none;
        };
        let p = phi_iv(self.mu, t0, t1);
        let (a, d) = (&self.attacker, &self.defender);
        let dv = IvVec::point(&(d.position - a.position))
            .add(IvVec::of(&(d.velocity - a.velocity), p.phi1));
        let d2 = dv.norm_sq();
        let dn = d2.sqrt();
        if !(dn.lo > 0.0) || !(p.phi2.lo > 0.0) {
            return none;
        }
        let (ra, rd) = (p.phi2.scale(u), p.phi2.scale(d.max_accel));
        let p22 = p.phi2.sqr();
        let along_a = p22
            .scale(u * u - d.max_accel * d.max_accel)
            .add(d2)
            .div(dn.scale(2.0));
        let along_d = p22
            .scale(d.max_accel * d.max_accel - u * u)
            .add(d2)
            .div(dn.scale(2.0));
        let h = ra.sqr().sub(along_a.sqr()).sqrt().scale(sign);
        let e = dv.over(dn);
        let n = e.perp();
        let unit = |al: Iv, r: Iv, flip: f64| e.times(al.scale(flip)).add(n.times(h)).over(r);
        let slope = |pl: &Player, ev: IvVec, r: Iv, k: f64| {
            ev.dot_f(&pl.velocity)
                .mul(p.decay)
                .add(p.phi1.scale(k))
                .mul(r)
                .scale(-2.0)
        };
        let (ea, ed) = (unit(along_a, ra, 1.0), unit(along_d, rd, -1.0));
        let sa = (u == a.max_accel).then(|| slope(a, ea, ra, u));
        let sd = Some(slope(d, ed, rd, d.max_accel));
        // the velocity of the point along the curve
        let (ca1, cd1) = (
            IvVec::of(&a.velocity, p.decay),
            IvVec::of(&d.velocity, p.decay),
        );
        let (ra1, rd1) = (p.phi1.scale(u), p.phi1.scale(d.max_accel));
        let ep = ea.perp();
        let den = ra.mul(ed.x.mul(ep.x).add(ed.y.mul(ep.y)));
        let inner = ca1.sub(cd1).add(ea.times(ra1));
        let num = rd1.sub(ed.x.mul(inner.x).add(ed.y.mul(inner.y)));
        let theta1 = num.div(den);
        let velocity = ca1.add(ea.times(ra1)).add(ep.times(ra.mul(theta1)));
        let tm = 0.5 * (t0 + t1);
        let mid = self.enclose(shape, tm, tm);
        Local {
            slopes: [sa, sd],
            velocity: velocity.is_finite().then_some(velocity),
            mid,
            dt: Iv::new(t0 - tm, t1 - tm).hull(Iv::point(0.0)),
        }
    }

    pub fn enclose(&self, shape: Shape, t0: f64, t1: f64) -> Option<IvVec> {
        let p = phi_iv(self.mu, t0, t1);
        match shape {
            Shape::Intersections { u, sign } => {
                let (a, d) = (&self.attacker, &self.defender);
                let dv = IvVec::point(&(d.position - a.position))
                    .add(IvVec::of(&(d.velocity - a.velocity), p.phi1));
                let d2 = dv.norm_sq();
                let dn = d2.sqrt();
                if !(dn.lo > 0.0) {
                    return Some(unbounded());
                }
                let ra = p.phi2.scale(u);
                let p22 = p.phi2.sqr();
                // along = (ra^2 - rd^2 + d^2) / (2 d)
                let along = p22
                    .scale(u * u - d.max_accel * d.max_accel)
                    .add(d2)
                    .div(dn.scale(2.0));
                let h2 = ra.sqr().sub(along.sqr());
                if h2.hi < 0.0 {
                    return None;
                }
                let h = h2.sqrt();
                let e = dv.over(dn);
                let perp = e.perp();
                let ca = IvVec::point(&a.position).add(IvVec::of(&a.velocity, p.phi1));
                let base = ca.add(e.times(along));
                let off = perp.times(h.scale(sign));
                Some(base.add(off))
            }
            Shape::Boundary { sign } => {
                let d = &self.defender;
                let v0 = d.velocity;
                let vv = v0.norm_squared();
                if vv == 0.0 {
                    return Some(IvVec::point(&d.position));
                }
                let g = widen_pos(grow(self.mu, t0), grow(self.mu, t1));
                let q = g.scale(d.max_accel);
                let m = Iv::point(vv).sub(q.sqr()).sqrt();
                let perp = Vec2::new(-v0.y, v0.x);
                // e = (-q v0 + sign m perp) / |v0|^2
                let e = IvVec::of(&(v0 * (-1.0 / vv)), q).add(IvVec::of(&(perp * (sign / vv)), m));
                Some(
                    IvVec::point(&d.position)
                        .add(IvVec::of(&v0, p.phi1))
                        .add(e.times(p.phi2.scale(d.max_accel))),
                )
            }
        }
    }
}

fn unbounded() -> IvVec {
    let all = Iv::new(f64::NEG_INFINITY, f64::INFINITY);
    IvVec { x: all, y: all }
}

/// What the configuration test needs of one player on a curve.
#[derive(Clone, Copy, Debug)]
pub struct Role {
    pub family: Family,
    /// Multiplicity of the curve's own root `sigma = t` (0: none).
    pub own: u8,
    /// Whether this player's strands matter on their own (false: only where they meet
    /// the other player's; the ADR-only test on L reads the defender's family only through
    /// its sign at the attacker's roots).
    pub alone: bool,
}

/// The outcome of [`Tracer::zones`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Zones {
    /// Disjoint, ascending time intervals that may hold an event (each below the
    /// resolution); the configuration is constant between them.
    pub zones: Vec<(f64, f64)>,
    /// Per zone: whether it is simple (at most one event inside, by a proof; see the
    /// module's notes), so that the test at its ends decides it.
    pub simple: Vec<bool>,
    /// Boxes examined.
    pub boxes: usize,
    /// False when a zone's points spread beyond the value resolution (the box budget ran
    /// out far from the resolution).
    pub complete: bool,
}

/// The event search on one curve piece.
pub struct Tracer<'a> {
    pub pair: &'a Pair,
    pub shape: Shape,
    pub roles: [Role; 2],
    /// The top of the rectangle: `T*`.
    pub top: f64,
    /// Time resolution of a zone.
    pub t_res: f64,
    /// Position resolution of a zone (the enclosure's width).
    pub x_res: f64,
    /// Width of the points' enclosure up to which a zone left by the budget still counts
    /// as resolved (the value is then decided to that width).
    pub v_res: f64,
    pub budget: usize,
}

/// A sigma range of the search with the kinematics at its two ends (computed once, where
/// the range is cut).
#[derive(Clone, Copy, Debug)]
struct SBox {
    s0: f64,
    s1: f64,
    p0: Phi,
    p1: Phi,
}

impl SBox {
    fn iv(&self) -> Iv {
        Iv::new(self.s0, self.s1)
    }
}

/// A time interval of the breadth-first search with its unresolved sigma boxes.
type Pending = (f64, f64, Vec<SBox>);

#[derive(Clone, Copy, PartialEq)]
enum Verdict {
    Clean,
    /// At most one event in the box over the whole time interval (see the module's notes).
    Single,
    Split,
}

impl Tracer<'_> {
    /// The event zones in `[t0, t1]`.
    pub fn zones(&self, t0: f64, t1: f64) -> Zones {
        let mut out = Zones {
            complete: true,
            ..Zones::default()
        };
        if !(t1 > t0) || !(self.top > 0.0) {
            return out;
        }
        // the sigma range [0, top] in equal parts to start with
        let n = 2;
        let cuts: Vec<(f64, Phi)> = (0..=n)
            .map(|i| {
                let c = if i == n {
                    self.top
                } else {
                    self.top * i as f64 / n as f64
                };
                (c, phi(self.pair.mu, c))
            })
            .collect();
        let s: Vec<SBox> = cuts
            .windows(2)
            .map(|w| SBox {
                s0: w[0].0,
                s1: w[1].0,
                p0: w[0].1,
                p1: w[1].1,
            })
            .collect();
        // breadth first: every time interval of one depth before the next depth, so that
        // a budget spent near a degenerate point (a cusp, where three roots meet) leaves
        // the smallest unresolved intervals, next to that point
        let mut budget = self.budget;
        let mut found: Vec<(f64, f64, bool)> = Vec::new();
        let mut queue: std::collections::VecDeque<Pending> =
            std::collections::VecDeque::from([(t0, t1, s)]);
        while let Some((a, b, sb)) = queue.pop_front() {
            if budget == 0 {
                found.push((a, b, false));
                continue;
            }
            out.boxes += self.step(a, b, sb, &mut found, &mut budget, &mut queue);
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        // merge touching zones (a simple zone stays on its own: its proof is for it alone)
        let mut merged: Vec<(f64, f64, bool)> = Vec::with_capacity(found.len());
        for z in found {
            match merged.last_mut() {
                Some(m) if z.0 <= m.1 && !m.2 && !z.2 => m.1 = m.1.max(z.1),
                _ => merged.push(z),
            }
        }
        // a zone is resolved when it is simple or its points lie within `v_res` of each
        // other
        out.complete = merged.iter().all(|&(a, b, simple)| {
            simple
                || self
                    .pair
                    .enclose(self.shape, a, b)
                    .is_none_or(|x| x.x.width().max(x.y.width()) <= self.v_res)
        });
        out.zones = merged.iter().map(|&(a, b, _)| (a, b)).collect();
        out.simple = merged.iter().map(|z| z.2).collect();
        out
    }

    /// One time interval of the breadth-first search: its sigma boxes checked (split in
    /// sigma while sigma is the wider side), the unresolved ones passed on to both halves
    /// of the interval, or the interval reported as a zone: at the resolution, or simple
    /// where its only unresolved box holds at most one event. Returns the boxes examined.
    fn step(
        &self,
        t0: f64,
        t1: f64,
        sboxes: Vec<SBox>,
        out: &mut Vec<(f64, f64, bool)>,
        budget: &mut usize,
        queue: &mut std::collections::VecDeque<Pending>,
    ) -> usize {
        let Some(xs) = self.pair.enclose(self.shape, t0, t1) else {
            return 0; // no point of the curve here
        };
        let tiv = Iv::new(t0, t1);
        let loc = self.pair.local(self.shape, t0, t1);
        let mut pending: Vec<SBox> = Vec::new();
        // boxes with at most one event each, held until the others are known
        let mut held: Vec<SBox> = Vec::new();
        let (pt0, pt1) = (phi(self.pair.mu, t0), phi(self.pair.mu, t1));
        let mut boxes = 0usize;
        let mut work = sboxes;
        let t_final = t1 - t0 <= self.t_res || xs.x.width().max(xs.y.width()) <= self.x_res;
        // split sigma where its width is what fails the box (the box is clean at the
        // middle sigma), else leave it to the halves in t
        let refine = |b: SBox, work: &mut Vec<SBox>, pending: &mut Vec<SBox>| {
            let (s0, s1) = (b.s0, b.s1);
            if (t_final || s1 - s0 > 2.0 * (t1 - t0)) && s1 - s0 > self.t_res * s1.max(1.0) {
                let m = 0.5 * (s0 + s1);
                let pm = phi(self.pair.mu, m);
                work.push(SBox { s1: m, p1: pm, ..b });
                work.push(SBox { s0: m, p0: pm, ..b });
            } else {
                pending.push(b);
            }
        };
        let check = |b: &SBox| self.check(&xs, &loc, tiv, b, (&pt0, &pt1));
        loop {
            while let Some(b) = work.pop() {
                if *budget == 0 {
                    out.push((t0, t1, false));
                    return boxes;
                }
                *budget -= 1;
                boxes += 1;
                match check(&b) {
                    Verdict::Clean => {}
                    Verdict::Single => held.push(b),
                    Verdict::Split => refine(b, &mut work, &mut pending),
                }
            }
            if pending.is_empty() && held.is_empty() {
                return boxes;
            }
            // the unresolved boxes as one box where they touch: at most one event in it
            // (its own proof, on its own edges) makes the interval a simple zone
            let mut all: Vec<SBox> = pending.iter().chain(held.iter()).copied().collect();
            all.sort_by(|a, b| a.s0.total_cmp(&b.s0));
            if all.windows(2).all(|w| w[0].s1 >= w[1].s0) {
                let top = all
                    .iter()
                    .fold(all[0], |m, b| if b.s1 > m.s1 { *b } else { m });
                let merged = SBox {
                    s1: top.s1,
                    p1: top.p1,
                    ..all[0]
                };
                if *budget == 0 {
                    out.push((t0, t1, false));
                    return boxes;
                }
                *budget -= 1;
                boxes += 1;
                match check(&merged) {
                    Verdict::Clean => return boxes,
                    Verdict::Single => {
                        out.push((t0, t1, true));
                        return boxes;
                    }
                    Verdict::Split => {}
                }
            }
            if held.is_empty() {
                break;
            }
            // more than one box may hold an event: refine the held ones as the others
            for b in std::mem::take(&mut held) {
                refine(b, &mut work, &mut pending);
            }
        }
        if pending.is_empty() {
            return boxes;
        }
        let m = 0.5 * (t0 + t1);
        if t_final || m <= t0 || m >= t1 {
            out.push((t0, t1, false));
            return boxes;
        }
        queue.push_back((t0, m, pending.clone()));
        queue.push_back((m, t1, pending));
        boxes
    }

    fn check(&self, xs: &IvVec, loc: &Local, t: Iv, b: &SBox, tp: (&Phi, &Phi)) -> Verdict {
        if !xs.is_finite() {
            return Verdict::Split;
        }
        let s = b.iv();
        let near_diag = s.lo <= t.hi && s.hi >= t.lo;
        let ps = phi_span(&b.p0, &b.p1);
        let mut hull_phi: Option<(PhiIv, PhiIv)> = None;
        let cs = [
            self.roles[0].family.centres(xs, &ps, loc),
            self.roles[1].family.centres(xs, &ps, loc),
        ];
        // per player: may it have a strand (other than its own root) in the box?
        let mut present = [false; 2];
        for (i, r) in self.roles.iter().enumerate() {
            if r.family.f_cc(&cs[i], &ps, loc).excludes_zero() {
                continue;
            }
            if r.own > 0 {
                // over t, and over the hull of the box and t (its ends are ends of one)
                let (pt, hp) = *hull_phi.get_or_insert_with(|| {
                    let lo = if b.s0 <= t.lo { &b.p0 } else { tp.0 };
                    let hi = if b.s1 >= t.hi { &b.p1 } else { tp.1 };
                    (phi_span(tp.0, tp.1), phi_span(lo, hi))
                });
                let q = r.family.divided(r.own, xs, s, t, &pt, &hp, loc.slopes[i]);
                if q.excludes_zero() {
                    continue;
                }
            }
            present[i] = true;
        }
        let alone = |i: usize| self.roles[i].alone;
        match present {
            [false, false] => Verdict::Clean,
            [true, true] => {
                // one crossing at most: the Jacobian of (F_A, F_D) in (sigma, t) is
                // regular on the box (each entry is an enclosure, so every matrix of the
                // hull is), and the strands that matter alone cannot fold or cross the top
                let Some(v) = loc.velocity else {
                    return Verdict::Split;
                };
                if near_diag {
                    return Verdict::Split;
                }
                let mut col = [(Iv::point(0.0), Iv::point(0.0)); 2];
                for (i, r) in self.roles.iter().enumerate() {
                    let fs = r.family.fs_cc(&cs[i], &ps, loc);
                    if r.alone && (!fs.excludes_zero() || !self.top_clean(r, xs, loc, s)) {
                        return Verdict::Split;
                    }
                    // dF/dt along the curve: dF/dx . x' = -2 c . x'
                    col[i] = (fs, cs[i].c.dot(v).scale(-2.0));
                }
                let det = col[0].0.mul(col[1].1).sub(col[0].1.mul(col[1].0));
                if det.excludes_zero() {
                    Verdict::Single
                } else {
                    Verdict::Split
                }
            }
            _ => {
                let i = if present[0] { 0 } else { 1 };
                if !alone(i) && !self.roles[1 - i].alone {
                    // neither matters alone: cannot happen (one of them always does)
                    return Verdict::Split;
                }
                if !alone(i) {
                    // this player's strands matter only where they meet the other's
                    return Verdict::Clean;
                }
                let r = &self.roles[i];
                if near_diag {
                    // F strictly convex or concave in sigma over the hull of the box and
                    // the interval: with the own root, two zeros there at most, counted
                    // with multiplicity, so no fold; clean where the own root stays simple
                    // (its slope excludes 0 over the interval: no other zero meets the
                    // diagonal)
                    let (Some((pt, hp)), Some(slope), 1) = (hull_phi, loc.slopes[i], r.own) else {
                        return Verdict::Split;
                    };
                    if !r.family.fss(xs, &hp).excludes_zero() || !self.top_clean(r, xs, loc, s) {
                        return Verdict::Split;
                    }
                    if slope.excludes_zero() {
                        return Verdict::Clean;
                    }
                    // the other zero meets the diagonal once at most: the own slope
                    // F_sigma(t; x(t)) is strictly monotone, its derivative F_sigma_sigma
                    // - 2 e^{-mu t} v0 . x' excluding 0 (d/dx F_sigma = -2 v0 e^{-mu sigma})
                    let Some(v) = loc.velocity else {
                        return Verdict::Split;
                    };
                    let ds = r
                        .family
                        .fss(xs, &pt)
                        .sub(v.dot_f(&r.family.v0).mul(pt.decay).scale(2.0));
                    return if ds.excludes_zero() {
                        Verdict::Single
                    } else {
                        Verdict::Split
                    };
                }
                if !self.top_clean(r, xs, loc, s) {
                    return Verdict::Split;
                }
                if r.family.fs_cc(&cs[i], &ps, loc).excludes_zero() {
                    return Verdict::Clean;
                }
                // a fold, at most once: convex or concave in sigma, monotone in t
                let Some(v) = loc.velocity else {
                    return Verdict::Split;
                };
                if r.family.fss_at(&cs[i].c, &ps).excludes_zero() && cs[i].c.dot(v).excludes_zero()
                {
                    Verdict::Single
                } else {
                    Verdict::Split
                }
            }
        }
    }

    /// Whether no strand crosses `sigma = T*` in the box (true below the top).
    fn top_clean(&self, r: &Role, xs: &IvVec, loc: &Local, s: Iv) -> bool {
        if s.hi < self.top {
            return true;
        }
        let pt = phi_iv(self.pair.mu, self.top, self.top);
        r.family.f_c(xs, &pt, loc).excludes_zero()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn up_and_down_step_past_their_argument() {
        let xs = [
            0.0,
            -0.0,
            f64::from_bits(1),
            -f64::from_bits(1),
            f64::MIN_POSITIVE,
            1.0,
            1.0 - f64::EPSILON / 2.0,
            -1.0,
            3.0e-300,
            1.5e300,
            f64::MAX,
            -f64::MAX,
            0.1,
            -7.25,
        ];
        // the next float by its bits (the reference; f64::next_up is newer than the MSRV)
        let next = |x: f64| -> f64 {
            if x == f64::INFINITY {
                x
            } else if x == 0.0 {
                f64::from_bits(1)
            } else if x > 0.0 {
                f64::from_bits(x.to_bits() + 1)
            } else {
                f64::from_bits(x.to_bits() - 1)
            }
        };
        let prev = |x: f64| -next(-x);
        for x in xs {
            assert!(up(x) > x && up(x) <= next(next(x)), "{x}");
            assert!(down(x) < x && down(x) >= prev(prev(x)), "{x}");
        }
        assert_eq!(up(f64::NEG_INFINITY), -f64::MAX);
        assert_eq!(up(f64::INFINITY), f64::INFINITY);
        assert!(up(f64::NAN).is_nan());
    }

    #[test]
    fn interval_operations_enclose_their_results() {
        let a = Iv::new(-1.0, 2.0);
        let b = Iv::new(3.0, 4.0);
        let m = a.mul(b);
        assert!(m.lo <= -4.0 && m.hi >= 8.0);
        let q = a.sqr();
        assert!(q.lo == 0.0 && q.hi >= 4.0);
        let d = b.div(Iv::new(2.0, 4.0));
        assert!(d.lo <= 0.75 && d.hi >= 2.0);
        assert!(!a.div(a).excludes_zero());
        let r = Iv::new(0.25, 4.0).sqrt();
        assert!(r.lo <= 0.5 && r.hi >= 2.0);
    }

    #[test]
    fn curve_enclosures_hold_the_curve() {
        let pair = Pair {
            attacker: Player::new([0.3, -0.2], [0.9, 0.4], 1.0),
            defender: Player::new([-0.5, 0.1], [1.6, -0.7], 2.0),
            mu: 0.7,
        };
        let cl = crate::regions::Classifier::new(crate::tangency::GameState {
            attacker: pair.attacker,
            defender: pair.defender,
            mu: pair.mu,
        });
        let d = &cl.defender;
        for (t0, t1) in [(0.2, 0.3), (0.5, 0.9), (1.0, 1.0001)] {
            for (b, sign) in [(0, 1.0), (1, -1.0)] {
                let bx = pair.enclose(Shape::Intersections { u: 1.0, sign }, t0, t1);
                for k in 0..=50 {
                    let t = t0 + (t1 - t0) * k as f64 / 50.0;
                    let x = cl.l_points(t)[b];
                    if x.x.is_finite() {
                        let bx = bx.expect("the curve has points here");
                        assert!(bx.distance_lower(&x) == 0.0, "{t} {x:?} {bx:?}");
                    }
                }
                // the velocity enclosure holds central differences of the points
                let loc = pair.local(Shape::Intersections { u: 1.0, sign }, t0, t1);
                if let Some(v) = loc.velocity {
                    for k in 1..50 {
                        let t = t0 + (t1 - t0) * k as f64 / 50.0;
                        let h = 1e-7 * (t1 - t0);
                        let (p, q) = (cl.l_points(t - h)[b], cl.l_points(t + h)[b]);
                        if p.x.is_finite() && q.x.is_finite() {
                            let dx = (q - p) / (2.0 * h);
                            let slack = 1e-5 * (1.0 + dx.norm());
                            assert!(
                                dx.x >= v.x.lo - slack
                                    && dx.x <= v.x.hi + slack
                                    && dx.y >= v.y.lo - slack
                                    && dx.y <= v.y.hi + slack,
                                "{t} {dx:?} {v:?}"
                            );
                        }
                    }
                }
                let bb = pair.enclose(Shape::Boundary { sign }, t0, t1).unwrap();
                for k in 0..=50 {
                    let t = t0 + (t1 - t0) * k as f64 / 50.0;
                    if t <= d.barrier_time() {
                        let x = d.boundary_point(t, sign);
                        assert!(bb.distance_lower(&x) == 0.0, "{t} {x:?} {bb:?}");
                    }
                }
            }
        }
    }
}
