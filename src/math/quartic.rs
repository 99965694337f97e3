//! Real roots of the depressed cubic `u³ + p·u + q` and of the depressed quartic
//! `u⁴ + p·u² + q·u + r`, in f64, for the ray–torus intersection.
//!
//! Design. A closed form (Ferrari: factor through a root of the resolvent cubic) is
//! fast but loses digits exactly where a renderer needs them: `q → 0` (rays through
//! the torus' axis, where Ferrari divides by a vanishing square root) and near-double
//! roots (grazing rays). Instead the quartic's real roots are *isolated* by its
//! critical points, the real roots of the derivative cubic `4u³ + 2p·u + q`: between
//! two consecutive critical points (and beyond the outer ones, up to a caller-given
//! bound) the quartic is monotone, so each such interval holds at most one root, and
//! it holds one exactly when the quartic changes sign across it. Each bracketed root
//! is then found by safeguarded Newton iteration on the quartic itself (Newton steps
//! that would leave the shrinking bracket are replaced by bisection, as in Numerical
//! Recipes' `rtsafe`, Press et al., *Numerical Recipes*, 3rd ed., §9.4), which
//! converges to full precision and cannot jump to another root.
//!
//! A double root is a critical point where the quartic is zero: it is found when the
//! quartic evaluates to exactly 0 there (a tangent ray); when rounding makes it a
//! tiny negative minimum it shows as two very close roots, and when it makes it a
//! tiny positive minimum as no root (a miss by less than the rounding of the
//! coefficients). A flat inflection (a double root of the derivative) does not change
//! the quartic's monotonicity, so the cubic solver may report it once or not at all.
//!
//! The cubic is solved in closed form (Viète's trigonometric form for three real
//! roots, Cardano's with the cancellation-free choice of cube root for one; e.g.
//! Press et al. §5.6, or Wikipedia, "Cubic equation") and each root is polished by
//! Newton steps on the cubic.

use std::f64::consts::TAU;

/// Up to four real roots, ascending.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Roots {
    values: [f64; 4],
    len: usize,
}

impl Roots {
    /// The roots, ascending.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }

    /// How many roots there are.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn push(&mut self, x: f64) {
        self.values[self.len] = x;
        self.len += 1;
    }
}

/// The distinct real roots of `u³ + p·u + q = 0`, ascending: three when the
/// discriminant `−(4p³ + 27q²)` is positive, else the one simple root (a double root,
/// where the discriminant is zero, may be left out: it is not a sign change).
pub fn depressed_cubic_roots(p: f64, q: f64) -> Roots {
    let mut roots = Roots::default();
    if p == 0.0 {
        roots.push(q.abs().cbrt().copysign(-q));
        return roots;
    }
    let discriminant = -(4.0 * p * p * p + 27.0 * q * q);
    if discriminant > 0.0 {
        // Viète: u_k = 2·√(−p/3)·cos(⅓·acos((3q/2p)·√(−3/p)) − 2πk/3); p < 0 here.
        let m = 2.0 * (-p / 3.0).sqrt();
        let arg = ((3.0 * q / (2.0 * p)) * (-3.0 / p).sqrt()).clamp(-1.0, 1.0);
        let theta = arg.acos() / 3.0;
        // θ ∈ [0, π/3]: cos(θ + 2π/3) ≤ cos(θ − 2π/3) ≤ cos θ, ascending as written;
        // sorted again after polishing in case two nearly equal roots swapped.
        let mut u = [m * (theta + TAU / 3.0).cos(), m * (theta - TAU / 3.0).cos(), m * theta.cos()];
        for x in &mut u {
            *x = polish_cubic(p, q, *x);
        }
        u.sort_by(f64::total_cmp);
        for x in u {
            roots.push(x);
        }
    } else {
        // Cardano: u = a − p/(3a), a = ∛(−q/2 − sign(q)·√(q²/4 + p³/27)), which adds
        // two terms of the same sign (no cancellation); a·(−p/(3a)) is the other cube root.
        let half_q = 0.5 * q;
        let d = (half_q * half_q + p * p * p / 27.0).max(0.0);
        let a = (half_q.abs() + d.sqrt()).cbrt().copysign(-q);
        let u = if a == 0.0 { 0.0 } else { a - p / (3.0 * a) };
        roots.push(polish_cubic(p, q, u));
    }
    roots
}

/// Newton steps on `u³ + p·u + q`, kept only while they reduce the residual.
fn polish_cubic(p: f64, q: f64, mut u: f64) -> f64 {
    let mut residual = (u * u * u + p * u + q).abs();
    for _ in 0..3 {
        let slope = 3.0 * u * u + p;
        if residual == 0.0 || slope == 0.0 {
            break;
        }
        let next = u - (u * u * u + p * u + q) / slope;
        let next_residual = (next * next * next + p * next + q).abs();
        if next_residual >= residual {
            break;
        }
        (u, residual) = (next, next_residual);
    }
    u
}

/// The depressed quartic `u⁴ + p·u² + q·u + r` and its derivative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepressedQuartic {
    /// The coefficient of `u²`.
    pub p: f64,
    /// The coefficient of `u`.
    pub q: f64,
    /// The constant term.
    pub r: f64,
}

impl DepressedQuartic {
    /// The value at `u` (Horner).
    #[inline]
    pub fn eval(&self, u: f64) -> f64 {
        let u2 = u * u;
        (u2 + self.p) * u2 + self.q * u + self.r
    }

    /// The value and the derivative at `u`.
    #[inline]
    fn eval_with_slope(&self, u: f64) -> (f64, f64) {
        let u2 = u * u;
        ((u2 + self.p) * u2 + self.q * u + self.r, (4.0 * u2 + 2.0 * self.p) * u + self.q)
    }

    /// All real roots in `[lo, hi]`, ascending (a root at a bracket end or a
    /// critical point where the value is exactly 0 counts once).
    pub fn roots_in(&self, lo: f64, hi: f64) -> Roots {
        let mut roots = Roots::default();
        self.scan(lo, hi, |x| {
            roots.push(x);
            true
        });
        roots
    }

    /// The smallest real root in `[lo, hi]`, if any.
    pub fn first_root_in(&self, lo: f64, hi: f64) -> Option<f64> {
        let mut first = None;
        self.scan(lo, hi, |x| {
            first = Some(x);
            false
        });
        first
    }

    /// Visits the roots in `[lo, hi]` in ascending order while `visit` returns true.
    fn scan(&self, lo: f64, hi: f64, mut visit: impl FnMut(f64) -> bool) {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return;
        }
        // Critical points: 4u³ + 2p·u + q = 0 ⇔ u³ + (p/2)·u + q/4 = 0.
        let critical = depressed_cubic_roots(0.5 * self.p, 0.25 * self.q);
        let mut ends = [lo; 5];
        let mut n = 1;
        for &c in critical.as_slice() {
            if c > ends[n - 1] && c < hi {
                ends[n] = c;
                n += 1;
            }
        }
        ends[n] = hi;
        let mut a = ends[0];
        let mut ga = self.eval(a);
        if ga == 0.0 && !visit(a) {
            return;
        }
        for &b in &ends[1..=n] {
            let gb = self.eval(b);
            if gb == 0.0 {
                if !visit(b) {
                    return;
                }
            } else if ((ga < 0.0 && gb > 0.0) || (ga > 0.0 && gb < 0.0)) && !visit(self.bracketed_root(a, b, ga, gb)) {
                return;
            }
            (a, ga) = (b, gb);
        }
    }

    /// The root in `(a, b)`, on which the quartic is monotone with `ga`, `gb` of
    /// opposite signs: safeguarded Newton from the secant point.
    fn bracketed_root(&self, a: f64, b: f64, ga: f64, gb: f64) -> f64 {
        // (neg, pos): the bracket ends where the value is negative and positive.
        let (mut neg, mut pos) = if ga < 0.0 { (a, b) } else { (b, a) };
        let mut x = a - ga * (b - a) / (gb - ga);
        if !(x > a.min(b) && x < a.max(b)) {
            x = 0.5 * (a + b);
        }
        let tol = 4.0 * f64::EPSILON * (a.abs().max(b.abs()));
        for _ in 0..100 {
            let (g, slope) = self.eval_with_slope(x);
            if g == 0.0 {
                return x;
            }
            if g < 0.0 {
                neg = x;
            } else {
                pos = x;
            }
            let newton = x - g / slope;
            let (l, h) = (neg.min(pos), neg.max(pos));
            let next = if newton > l && newton < h { newton } else { 0.5 * (l + h) };
            if (next - x).abs() <= tol || h - l <= tol {
                return next;
            }
            x = next;
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(u − a)(u − b)(u − c)(u − d)` for a + b + c + d = 0, as a depressed quartic.
    fn from_roots(a: f64, b: f64, c: f64, d: f64) -> DepressedQuartic {
        assert!((a + b + c + d).abs() < 1e-12);
        // Elementary symmetric polynomials: u⁴ − e1·u³ + e2·u² − e3·u + e4.
        let e2 = a * b + a * c + a * d + b * c + b * d + c * d;
        let e3 = a * b * c + a * b * d + a * c * d + b * c * d;
        let e4 = a * b * c * d;
        DepressedQuartic { p: e2, q: -e3, r: e4 }
    }

    fn assert_roots(got: &Roots, expected: &[f64], tol: f64) {
        assert_eq!(got.len(), expected.len(), "{:?} vs {expected:?}", got.as_slice());
        for (g, e) in got.as_slice().iter().zip(expected) {
            assert!((g - e).abs() <= tol, "{:?} vs {expected:?}", got.as_slice());
        }
    }

    #[test]
    fn cubic_with_three_real_roots_gives_them_ascending() {
        // (u + 3)(u − 1)(u − 2) = u³ − 7u + 6.
        assert_roots(&depressed_cubic_roots(-7.0, 6.0), &[-3.0, 1.0, 2.0], 1e-14);
        // u³ − u = u(u − 1)(u + 1): q = 0.
        assert_roots(&depressed_cubic_roots(-1.0, 0.0), &[-1.0, 0.0, 1.0], 1e-15);
    }

    #[test]
    fn cubic_with_one_real_root_gives_it() {
        // u³ + u − 2 = (u − 1)(u² + u + 2).
        assert_roots(&depressed_cubic_roots(1.0, -2.0), &[1.0], 1e-15);
        // u³ + 8: p = 0.
        assert_roots(&depressed_cubic_roots(0.0, 8.0), &[-2.0], 1e-15);
        // u³ + 1e-9·u + 1e-30: the root ≈ −1e-21 without cancellation.
        let r = depressed_cubic_roots(1e-9, 1e-30);
        assert!((r.as_slice()[0] + 1e-21).abs() < 1e-35, "{:?}", r.as_slice());
    }

    #[test]
    fn quartic_with_four_simple_roots_gives_all_ascending() {
        let q = from_roots(-3.0, -1.0, 0.5, 3.5);
        assert_roots(&q.roots_in(-10.0, 10.0), &[-3.0, -1.0, 0.5, 3.5], 1e-13);
        assert_eq!(q.first_root_in(-10.0, 10.0), Some(q.roots_in(-10.0, 10.0).as_slice()[0]));
        // Clipped to [−2, 1]: only the middle two.
        assert_roots(&q.roots_in(-2.0, 1.0), &[-1.0, 0.5], 1e-13);
        assert!((q.first_root_in(0.0, 10.0).unwrap() - 0.5).abs() < 1e-13);
    }

    #[test]
    fn biquadratic_quartic_with_q_zero_is_solved_exactly() {
        // (u² − 1)(u² − 4): Ferrari's weak case (q = 0).
        let q = DepressedQuartic { p: -5.0, q: 0.0, r: 4.0 };
        assert_roots(&q.roots_in(-3.0, 3.0), &[-2.0, -1.0, 1.0, 2.0], 1e-15);
    }

    #[test]
    fn double_root_at_a_critical_point_counts_once() {
        // (u − 1)²(u + 1)² = u⁴ − 2u² + 1: the roots ±1 are both minima, value exactly 0.
        let q = DepressedQuartic { p: -2.0, q: 0.0, r: 1.0 };
        assert_roots(&q.roots_in(-5.0, 5.0), &[-1.0, 1.0], 1e-15);
        // (u − 1)²(u + 0.5)(u + 1.5): a double root next to two simple ones.
        let q = from_roots(1.0, 1.0, -0.5, -1.5);
        let r = q.roots_in(-5.0, 5.0);
        assert!((r.as_slice()[0] + 1.5).abs() < 1e-13 && (r.as_slice()[1] + 0.5).abs() < 1e-13, "{:?}", r.as_slice());
        // The double root shows as a root (or two within 1e-7 of it): √ of the rounding.
        assert!(r.as_slice()[2..].iter().all(|x| (x - 1.0).abs() < 1e-7), "{:?}", r.as_slice());
    }

    #[test]
    fn close_simple_roots_are_separated() {
        // Roots 1 ± 1e-6: the quartic dips to −1e-12·(…) between them.
        let q = from_roots(1.0 - 1e-6, 1.0 + 1e-6, -0.7, -1.3);
        let r = q.roots_in(-2.0, 2.0);
        assert_roots(&r, &[-1.3, -0.7, 1.0 - 1e-6, 1.0 + 1e-6], 1e-10);
    }

    #[test]
    fn no_real_roots_gives_none() {
        // (u² + 1)(u² + 2).
        let q = DepressedQuartic { p: 3.0, q: 0.0, r: 2.0 };
        assert!(q.roots_in(-100.0, 100.0).is_empty());
        assert_eq!(q.first_root_in(-100.0, 100.0), None);
        // An empty or reversed range.
        assert!(from_roots(-1.0, -0.5, 0.5, 1.0).roots_in(2.0, -2.0).is_empty());
    }

    #[test]
    fn random_quartics_from_roots_round_trip() {
        let mut rng = fastrand::Rng::with_seed(11);
        for _ in 0..10_000 {
            let mut r: Vec<f64> = (0..3).map(|_| rng.f64() * 4.0 - 2.0).collect();
            r.push(-r.iter().sum::<f64>());
            r.sort_by(f64::total_cmp);
            let q = from_roots(r[0], r[1], r[2], r[3]);
            let gap = r.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
            if gap < 0.05 {
                continue;
            }
            let got = q.roots_in(-10.0, 10.0);
            // A root moves by about (rounding of the value ≈ 1e-16·6⁴)/|g'(root)|, and
            // |g'| ≥ gap³ ≥ 1.25e-4 here: 1e-9 leaves a margin.
            assert_roots(&got, &r, 1e-9);
        }
    }
}
