//! The regularised incomplete beta function I_x(a, b) and its inverse in x.
//!
//! I_x(a, b) = B(x; a, b) / B(a, b), with B(x; a, b) = ∫₀ˣ t^(a-1) (1-t)^(b-1) dt.
//!
//! - Evaluation: DiDonato & Morris (1992), "Algorithm 708: Significant digit
//!   computation of the incomplete beta function ratios", ACM TOMS 18(3) 360-373:
//!   their continued fraction BFRAC for a, b > 1, on the tail between 0 and the mean
//!   (the symmetry I_x(a, b) = 1 - I_{1-x}(b, a) for the other), and a recurrence step
//!   for a or b < 1 (see `tails`). Numerical Recipes' fraction (3rd ed. §6.4, with
//!   Lentz's method) was tried first and dropped: it forms 1 - (a+b)x/(a+1) from a
//!   rounded x, and near y = 1 with a = 1e5 it came out 3e-12 off. Both tails are
//!   returned, each with relative accuracy when it is the smaller one
//!   (`beta_inc_both`).
//! - The prefactor x^a (1-x)^b / B(a, b): for a, b >= 10 it is computed as in
//!   DiDonato & Morris (1992, ACM TOMS 18(3) 360-373, BRCOMP), with Stirling's series
//!   for ln Γ and the logarithms written as a·φ(x/x₀) + b·φ(y/y₀), φ(t) = t - 1 - ln t,
//!   x₀ = a/(a+b): the terms of size a ln x that would otherwise cancel never appear,
//!   and the relative error stays a few ulps times the exponent even at a, b = 1e5.
//! - ln B(a, b): Stirling's series with its remainder Δ(x) (Bernoulli terms to x⁻¹³)
//!   for the large arguments, `special::ln_gamma` (Lanczos) only below 20. Lanczos
//!   alone is not enough at n = 1e5: its (x - 1/2) ln(x + 6.5) term is 1.1e6 there, so
//!   ln Γ carries an absolute error near 1e-10, which is a relative error of 1e-10 in
//!   I_x after ln Γ(a) + ln Γ(b) - ln Γ(a+b) cancels.
//! - Inverse: Newton's method on ln I as a function of t = ln(x/(1-x)) (nearly
//!   linear in both tails: ln I ≈ a ln x in the lower one), with x and 1 - x carried
//!   separately so that both keep their relative precision, kept inside a bracket that
//!   every evaluation narrows, and a bisection in t whenever a step leaves the bracket
//!   or fails to halve the residual. Start: the approximation of Numerical Recipes
//!   §6.4 (`invbetai`). The lower tail p <= 1/2 is solved directly and the upper tail
//!   through I_x(a, b) = 1 - I_{1-x}(b, a), so the small probability is never formed
//!   as 1 - p.

use crate::stats::special::ln_gamma;

/// ln √(2π).
const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_741_78;
/// Machine epsilon, the continued fraction's stopping test.
const EPS: f64 = f64::EPSILON;

/// Stirling remainder Δ(x) = ln Γ(x) - [(x - 1/2) ln x - x + ln √(2π)] for x >= 10:
/// Σ B₂ₖ / (2k (2k-1) x^(2k-1)), k = 1..7; the first omitted term is 3e-17 at x = 10.
fn stirling_delta(x: f64) -> f64 {
    let r = 1.0 / x;
    let r2 = r * r;
    r * (1.0 / 12.0
        + r2 * (-1.0 / 360.0
            + r2 * (1.0 / 1260.0
                + r2 * (-1.0 / 1680.0
                    + r2 * (1.0 / 1188.0 + r2 * (-691.0 / 360_360.0 + r2 * (1.0 / 156.0)))))))
}

/// ln B(a, b) = ln Γ(a) + ln Γ(b) - ln Γ(a + b) for a, b > 0.
pub fn ln_beta(a: f64, b: f64) -> f64 {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    let s = a + b;
    if a >= 10.0 {
        // Both large: the Stirling forms of the three ln Γ combined by hand, so that
        // only O(a) terms (not O(a ln a)) are added.
        LN_SQRT_2PI - 0.5 * s.ln()
            + (a - 0.5) * (a / s).ln()
            + (b - 0.5) * (-a / s).ln_1p()
            + (stirling_delta(a) + stirling_delta(b) - stirling_delta(s))
    } else if b >= 10.0 {
        // ln Γ(b) - ln Γ(a + b) by Stirling, as DiDonato & Morris' ALGDIV.
        let diff =
            -(b - 0.5) * (a / b).ln_1p() - a * s.ln() + a + (stirling_delta(b) - stirling_delta(s));
        ln_gamma(a) + diff
    } else if a.fract() == 0.0 && b.fract() == 0.0 && s <= 19.0 {
        // Integers (the binomial bounds' case): (a-1)! (b-1)! / (a+b-1)! from exact
        // factorials (17! < 2^53), one rounding each in the division and the log,
        // where Lanczos would leave ~1e-15 absolute (ln B(1, 1) = -1.8e-15).
        let fact = |m: f64| (2..m as u64).fold(1.0, |acc, i| acc * i as f64);
        (fact(a) * fact(b) / fact(s)).ln()
    } else {
        ln_gamma(a) + ln_gamma(b) - ln_gamma(s)
    }
}

/// φ(1 + u) = u - ln(1 + u) for u > -1, without cancellation for small u.
fn phi1(u: f64) -> f64 {
    if u.abs() < 0.125 {
        // Σ_{k>=2} (-u)^k / k; 0.125^20 / 20 is below 1e-19.
        let mut term = u * u;
        let mut sum = 0.0;
        let mut k = 2.0;
        while k <= 21.0 {
            sum += term / k;
            term *= -u;
            k += 1.0;
        }
        sum
    } else {
        u - u.ln_1p()
    }
}

/// ln(x^a y^b / B(a, b)) with y = 1 - x, both given (the smaller is the exact one).
fn ln_front(a: f64, b: f64, x: f64, y: f64) -> f64 {
    if a >= 10.0 && b >= 10.0 {
        let s = a + b;
        // With d = λ accurate, u = -d/a and v = d/b keep their relative accuracy.
        let d = lambda(a, b, x, y);
        let e = a * phi1(-d / a) + b * phi1(d / b);
        let corr = stirling_delta(a) + stirling_delta(b) - stirling_delta(s);
        -e - corr + 0.5 * (a / s * b).ln() - LN_SQRT_2PI
    } else {
        let (lnx, lny) = if x <= y {
            (x.ln(), (-x).ln_1p())
        } else {
            ((-y).ln_1p(), y.ln())
        };
        a * lnx + b * lny - ln_beta(a, b)
    }
}

/// Both tails and the logs the inverse needs, at (x, y = 1 - x).
struct Tails {
    /// I_x(a, b).
    lower: f64,
    /// 1 - I_x(a, b).
    upper: f64,
    /// ln I_x(a, b), finite even where `lower` underflows.
    ln_lower: f64,
    /// ln(x^a y^b / B(a, b)).
    ln_front: f64,
}

/// λ = a - (a+b)x = (a+b)y - b, from whichever of x, y is exact, with one rounding
/// (fma): it is the distance from the mean that the prefactor and BFRAC need.
fn lambda(a: f64, b: f64, x: f64, y: f64) -> f64 {
    let s = a + b;
    if x <= y {
        (-x).mul_add(s, a)
    } else {
        y.mul_add(s, -b)
    }
}

/// DiDonato & Morris' continued fraction BFRAC for I_x(a, b) / (x^a y^b / B(a, b)),
/// a, b > 1, λ = a - (a+b)x >= 0 (at or below the mean). Unlike NR's fraction (its
/// first denominator is 1 - (a+b)x/(a+1)), it takes λ rather than forming it from a
/// rounded y: with y = 1 - 1e-4 and a = 1e5 that cancellation left NR's fraction
/// ~3e-12 off (stopping early on noise), where this one stays at a few ulps.
fn bfrac(a: f64, b: f64, x: f64, y: f64, lambda: f64) -> f64 {
    let c = 1.0 + lambda;
    let c0 = b / a;
    let c1 = 1.0 + 1.0 / a;
    let yp1 = y + 1.0;
    let (mut n, mut p, mut s) = (0.0, 1.0, a + 1.0);
    let (mut an, mut bn, mut anp1, mut bnp1) = (0.0, 1.0, 1.0, c / c1);
    let mut r = c1 / c;
    // About 3√max(a, b) terms at worst (near the mean); the cap only guards NaN.
    for _ in 0..1_000_000u32 {
        n += 1.0;
        let t = n / a;
        let w = n * (b - n) * x;
        let e = a / s;
        let alpha = p * (p + c0) * e * e * (w * x);
        let e = (1.0 + t) / (c1 + t + t);
        let beta = n + w / s + e * (c + n * yp1);
        p = 1.0 + t;
        s += 2.0;
        let t = alpha * an + beta * anp1;
        an = anp1;
        anp1 = t;
        let t = alpha * bn + beta * bnp1;
        bn = bnp1;
        bnp1 = t;
        let r0 = r;
        r = anp1 / bnp1;
        if (r - r0).abs() <= EPS * r {
            break;
        }
        // Rescale so that the recurrences neither overflow nor underflow.
        an /= bnp1;
        bn /= bnp1;
        anp1 = r;
        bnp1 = 1.0;
    }
    r
}

/// ln(e^u + e^v).
fn ln_add_exp(u: f64, v: f64) -> f64 {
    let (hi, lo) = if u >= v { (u, v) } else { (v, u) };
    if hi == f64::NEG_INFINITY {
        return hi;
    }
    hi + (lo - hi).exp().ln_1p()
}

/// The smaller tail as computed, the larger as 1 minus it.
fn settle(lower: f64, upper: f64, ln_lower: f64, ln_front: f64) -> Tails {
    if lower <= upper {
        Tails {
            lower,
            upper: 1.0 - lower,
            ln_lower,
            ln_front,
        }
    } else {
        Tails {
            lower: 1.0 - upper,
            upper,
            ln_lower: (-upper).ln_1p(),
            ln_front,
        }
    }
}

/// Both tails at (x, y = 1 - x), x, y > 0 both given to full relative precision.
///
/// - a, b > 1: BFRAC for the tail below/above the mean (λ >= 0 or < 0).
/// - a = 1 or b = 1: the closed forms 1 - y^b and x^a (the binomial bounds at k = 1
///   and k = n - 1).
/// - a < 1 or b < 1: one step of I_x(a, b) = I_x(a+1, b) + x^a y^b / (a B(a, b)) or
///   I_x(a, b) = I_x(a, b+1) - x^a y^b / (b B(a, b)) (Abramowitz & Stegun 26.5.16)
///   brings the parameter above 1. The tail that gets a sum of positive terms is
///   exact to rounding; the other may cancel, but only by the modest ratio of
///   neighbouring tails, where NR's fraction had lost up to 2e-12 relative for a =
///   0.5, b = 1e5, x = 7e-5 (the conditioning of its first denominator near y = 1).
fn tails(a: f64, b: f64, x: f64, y: f64) -> Tails {
    let lf = ln_front(a, b, x, y);
    let (lx, ly) = if x <= y {
        (x.ln(), (-x).ln_1p())
    } else {
        ((-y).ln_1p(), y.ln())
    };
    if a == 1.0 {
        let ln_upper = b * ly;
        let lower = -ln_upper.exp_m1();
        return settle(lower, ln_upper.exp(), lower.ln(), lf);
    }
    if b == 1.0 {
        let ln_lower = a * lx;
        return settle(ln_lower.exp(), -ln_lower.exp_m1(), ln_lower, lf);
    }
    if a > 1.0 && b > 1.0 {
        let lam = lambda(a, b, x, y);
        return if lam >= 0.0 {
            let ln_lower = lf + bfrac(a, b, x, y, lam).ln();
            let lower = ln_lower.exp();
            settle(lower, 1.0 - lower, ln_lower, lf)
        } else {
            let upper = (lf + bfrac(b, a, y, x, -lam).ln()).exp();
            settle(1.0 - upper, upper, (-upper).ln_1p(), lf)
        };
    }
    if a < 1.0 {
        let sh = tails(a + 1.0, b, x, y);
        let ln_t = lf - a.ln();
        let ln_lower = ln_add_exp(sh.ln_lower, ln_t);
        return settle(ln_lower.exp(), sh.upper - ln_t.exp(), ln_lower, lf);
    }
    // b < 1 < a.
    let sh = tails(a, b + 1.0, x, y);
    let ln_t = lf - b.ln();
    let ln_lower = sh.ln_lower + (-(ln_t - sh.ln_lower).exp()).ln_1p();
    settle(ln_lower.exp(), sh.upper + ln_t.exp(), ln_lower, lf)
}

/// (I_x(a, b), 1 - I_x(a, b)) for a, b > 0 and 0 <= x <= 1. Whichever of the two is
/// the smaller is accurate to about 1e-14 relative (a few ulps times the exponent of
/// the prefactor; see the module notes); the other is 1 minus it.
pub fn beta_inc_both(a: f64, b: f64, x: f64) -> (f64, f64) {
    debug_assert!(a > 0.0 && b > 0.0, "beta_inc: a = {a}, b = {b} must be > 0");
    if x.is_nan() || a.is_nan() || b.is_nan() {
        return (f64::NAN, f64::NAN);
    }
    if x <= 0.0 {
        return (0.0, 1.0);
    }
    if x >= 1.0 {
        return (1.0, 0.0);
    }
    let t = tails(a, b, x, 1.0 - x);
    (t.lower, t.upper)
}

/// I_x(a, b), the regularised incomplete beta function (the Beta(a, b) cdf at x).
pub fn beta_inc(a: f64, b: f64, x: f64) -> f64 {
    beta_inc_both(a, b, x).0
}

/// x with I_x(a, b) = p, for a, b > 0 and 0 <= p <= 1 (0 at p = 0, 1 at p = 1).
pub fn beta_inc_inv(a: f64, b: f64, p: f64) -> f64 {
    debug_assert!(
        a > 0.0 && b > 0.0,
        "beta_inc_inv: a = {a}, b = {b} must be > 0"
    );
    if p.is_nan() || !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p <= 0.5 {
        solve(a, b, p).0
    } else {
        solve(b, a, 1.0 - p).1
    }
}

/// x with 1 - I_x(a, b) = q (the upper tail given directly, so that q = 1e-12 is not
/// first rounded into 1 - q): 1 at q = 0, 0 at q = 1.
pub fn beta_inc_inv_upper(a: f64, b: f64, q: f64) -> f64 {
    debug_assert!(
        a > 0.0 && b > 0.0,
        "beta_inc_inv_upper: a = {a}, b = {b} must be > 0"
    );
    if q.is_nan() || !(0.0..=1.0).contains(&q) {
        return f64::NAN;
    }
    if q <= 0.5 {
        solve(b, a, q).1
    } else {
        solve(a, b, 1.0 - q).0
    }
}

/// Initial guess for I_x(a, b) = p (NR 3rd ed. §6.4, `invbetai`).
fn initial_guess(a: f64, b: f64, p: f64) -> f64 {
    let x = if a >= 1.0 && b >= 1.0 {
        // Normal approximation to the quantile, corrected for skewness (AS 109's).
        let pp = if p < 0.5 { p } else { 1.0 - p };
        let t = (-2.0 * pp.ln()).sqrt();
        let mut z = (2.30753 + t * 0.27061) / (1.0 + t * (0.99229 + t * 0.04481)) - t;
        if p < 0.5 {
            z = -z;
        }
        let al = (z * z - 3.0) / 6.0;
        let h = 2.0 / (1.0 / (2.0 * a - 1.0) + 1.0 / (2.0 * b - 1.0));
        let w = z * (al + h).sqrt() / h
            - (1.0 / (2.0 * b - 1.0) - 1.0 / (2.0 * a - 1.0)) * (al + 5.0 / 6.0 - 2.0 / (3.0 * h));
        a / (a + b * (2.0 * w).exp())
    } else {
        // The two power-law tails, weighted.
        let lna = (a / (a + b)).ln();
        let lnb = (b / (a + b)).ln();
        let t = (a * lna).exp() / a;
        let u = (b * lnb).exp() / b;
        let w = t + u;
        if p < t / w {
            (a * w * p).powf(1.0 / a)
        } else {
            1.0 - (b * w * (1.0 - p)).powf(1.0 / b)
        }
    };
    if x.is_finite() && x > 0.0 && x < 1.0 {
        x
    } else {
        0.5
    }
}

/// (x, 1 - x) with I_x(a, b) = p, for 0 <= p <= 1/2, each of the two to a few ulps in
/// relative terms (see the module notes for the method).
fn solve(a: f64, b: f64, p: f64) -> (f64, f64) {
    if p <= 0.0 {
        return (0.0, 1.0);
    }
    let ln_p = p.ln();
    // The iterate is t = ln(x / y), carried as the pair (x, y) so that whichever is
    // small keeps its full relative precision (x = 1 - 1e-20 is a valid answer of the
    // upper-tail inverse through the symmetry, and only y can hold it). Bracket in t:
    // I(t_lo) < p < I(t_hi).
    let (mut t_lo, mut t_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let logit = |x: f64, y: f64| x.ln() - y.ln();
    let from_logit = |t: f64| (1.0 / (1.0 + (-t).exp()), 1.0 / (1.0 + t.exp()));
    let x0 = initial_guess(a, b, p);
    let (mut x, mut y) = (x0, 1.0 - x0);
    let mut prev_g = f64::INFINITY;
    // The evaluated point with the smallest residual, returned if the iteration ends
    // on the noise floor rather than on a converged step.
    let mut best = (f64::INFINITY, x, y);
    for _ in 0..300 {
        let tl = tails(a, b, x, y);
        let g = tl.ln_lower - ln_p;
        if g.is_nan() {
            break;
        }
        if g.abs() < best.0 {
            best = (g.abs(), x, y);
        }
        if g == 0.0 {
            break;
        }
        let t = logit(x, y);
        if g < 0.0 {
            t_lo = t;
        } else {
            t_hi = t;
        }
        // d ln I / dt = x y f'(x) / I = front / I, formed in logs so that neither
        // factor underflows in the far tail.
        let delta = g / (tl.ln_front - tl.ln_lower).exp();
        let t_new = t - delta;
        // A step this small is already at the evaluation's noise (ε times the exponent
        // of the prefactor); if it no longer reduces the residual, stop.
        let small = delta.abs() <= 1e-9 * (1.0 + t.abs());
        if small && g.abs() >= prev_g {
            break;
        }
        let newton_ok =
            delta.is_finite() && t_new > t_lo && t_new < t_hi && (small || g.abs() <= 0.5 * prev_g);
        prev_g = g.abs();
        if newton_ok {
            // x' = x / (x + y e^δ), y' = y e^δ / (x + y e^δ): the logit moves by -δ,
            // and both stay relatively accurate.
            let w = y * delta.exp();
            (x, y) = (x / (x + w), w / (x + w));
            // Converged when the step moved x and y by a few ulps (relative changes
            // y·δ and x·δ).
            if delta.abs() <= 4.0 * EPS {
                return (x, y);
            }
        } else {
            if t_hi - t_lo <= 4.0 * EPS * (1.0 + t_lo.abs().max(t_hi.abs())) {
                break; // the bracket has closed to a few ulps of t
            }
            let t_mid = if t_lo == f64::NEG_INFINITY {
                t_hi - (1.0 + t_hi.abs())
            } else if t_hi == f64::INFINITY {
                t_lo + (1.0 + t_lo.abs())
            } else {
                0.5 * (t_lo + t_hi)
            };
            (x, y) = from_logit(t_mid);
        }
    }
    (best.1, best.2)
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference values from mpmath 1.3 at 40-50 digits, evaluated at the doubles written
    // here: ln B from mpmath.log(mpmath.beta(a, b)); I_x from mpmath.betainc(a, b, 0, x,
    // regularized=True) for non-integer a, b and, for integers, from the identity
    // I_x(a, b) = P(Bin(a + b - 1, x) >= a) summed term by term (mpmath's
    // hypergeometric series does not converge at a, b = 1e5); the inverses by a secant
    // search on ln I to 1e-34, started from scipy.special.betaincinv.

    #[test]
    fn ln_beta_matches_mpmath() {
        // (a, b, ln B(a, b)); absolute tolerance 1e-13 + 4e-16·|ln B| (a few ulps of the
        // result: the O(a) sums in ln_beta round at that size), which the plain
        // Lanczos ln Γ(a) + ln Γ(b) - ln Γ(a + b) misses at a, b = 1e5 by 1e-10.
        let cases: [(f64, f64, f64); 10] = [
            (0.5, 0.5, 1.1447298858494002),
            (1.0, 1.0, 0.0),
            (3.0, 7.0, -5.5294290875114233),
            (0.5, 12.0, -0.65967472313785978),
            (9.5, 10.5, -13.709925546998462),
            (25.0, 30.0, -38.278343897914853),
            (1.0, 1e5, -11.512925464970228),
            (1e5, 1e5, -138633.92706134806),
            (100.0, 99901.0, -792.10882470177506),
            (0.5, 1e5, -5.1840965395604141),
        ];
        for (a, b, want) in cases {
            let got = ln_beta(a, b);
            let tol = 1e-13 + 4e-16 * want.abs();
            assert!(
                (got - want).abs() <= tol,
                "ln B({a}, {b}) = {got}, want {want}"
            );
            assert_eq!(ln_beta(a, b), ln_beta(b, a));
        }
    }

    #[test]
    fn incomplete_beta_matches_mpmath() {
        // (a, b, x, I_x(a, b), 1 - I_x(a, b)); the smaller tail to relative 1e-12 (the
        // module claims about 1e-14; 1e-12 leaves room for the exponent of the far-tail
        // cases, up to 600), the larger to absolute 4e-15 (the Lanczos ln Γ of the
        // non-integer small a, b is good to about 1e-15 absolute).
        let cases: [(f64, f64, f64, f64, f64); 16] = [
            (0.5, 0.5, 0.3, 0.36901011956554538, 0.63098988043445462),
            (2.0, 3.0, 0.4, 0.52480000000000004, 0.47519999999999996),
            (1.0, 299.0, 0.01, 0.95046374336233752, 0.049536256637662478),
            (1.0, 1e5, 1e-4, 0.99995462276604104, 4.5377233958961151e-5),
            (
                10.0,
                991.0,
                0.001,
                1.0742833868464873e-7,
                0.99999989257166132,
            ),
            (
                9981.0,
                20.0,
                0.995,
                4.5617442122253812e-7,
                0.99999954382557878,
            ),
            (1e5, 1e5, 0.5, 0.5, 0.5),
            (1e5, 1e5, 0.497, 0.0036449523647139963, 0.996355047635286),
            (1e5, 1e5, 0.49, 1.8571347290404196e-19, 1.0),
            (5e4, 5e4, 0.45, 7.2478629647158229e-221, 1.0),
            (0.5, 1e5, 1e-9, 0.011283401455349908, 0.98871659854465009),
            (30.0, 40.0, 0.9, 1.0, 1.2120605905517758e-22),
            // Where NR's fraction was 3e-12 and 2e-12 off (y near 1, one parameter 1e5),
            // a b < 1 case and a both-below-1 case (two recurrence steps).
            (
                2.5,
                1e5,
                1.0256899840460928e-4,
                0.99900000000000008,
                9.9999999999992361e-4,
            ),
            (
                0.5,
                100000.5,
                6.784048066388006e-5,
                0.99976999794866195,
                2.3000205133805362e-4,
            ),
            (
                100000.5,
                0.7,
                0.9999328803810911,
                5.0898754924293895e-4,
                0.99949101245075706,
            ),
            (0.7, 0.5, 0.3, 0.26324097994480076, 0.73675902005519924),
        ];
        for (a, b, x, lo, up) in cases {
            let (l, u) = beta_inc_both(a, b, x);
            let check = |got: f64, want: f64, other: f64| {
                if want <= other {
                    let err = if want == 0.0 {
                        got
                    } else {
                        (got - want) / want
                    };
                    assert!(err.abs() <= 1e-12, "I({a},{b},{x}): {got} vs {want}");
                } else {
                    assert!(
                        (got - want).abs() <= 1e-15,
                        "I({a},{b},{x}): {got} vs {want}"
                    );
                }
            };
            check(l, lo, up);
            check(u, up, lo);
        }
    }

    #[test]
    fn inverse_matches_mpmath() {
        // (a, b, p, x with I_x(a, b) = p); absolute 1e-12 (the brief's requirement)
        // and, for the small x of the far tails, relative 1e-12 as well.
        let cases: [(f64, f64, f64, f64); 10] = [
            (1.0, 300.0, 0.025, 8.4389132317800444e-5),
            (299.0, 1.0, 0.05, 0.99003085320710073),
            (0.5, 0.5, 1e-12, 2.4674011002723396e-24),
            (0.5, 1e5, 1e-12, 7.8540012689531113e-30),
            (1e5, 0.5, 1e-12, 0.99974581103639219),
            (1e5, 1e5, 1e-12, 0.49213568461230068),
            (1e5, 1e5, 0.975, 0.50219129856830798),
            (2.0, 9999.0, 0.001, 4.5404184964196187e-6),
            (9990.0, 12.0, 0.995, 0.99950558800569439),
            (3.0, 5.0, 0.5, 0.36411608644808261),
        ];
        for (a, b, p, want) in cases {
            let got = beta_inc_inv(a, b, p);
            assert!(
                (got - want).abs() <= 1e-12,
                "inv({a},{b},{p}) = {got}, want {want}"
            );
            assert!(
                ((got - want) / want).abs() <= 1e-12,
                "inv({a},{b},{p}) relative"
            );
        }
    }

    #[test]
    fn inverse_round_trips_in_both_tails() {
        // For every (a, b) of a grid over [0.5, 1e5]² and tail probabilities down to
        // 1e-12, the inverses of the lower and of the upper tail reproduce the tail at
        // the returned x. Tolerance: relative 1e-12 (the evaluation's own accuracy at
        // these exponents) plus what the double grid forces: x is a double, and the
        // solver returns it to a few ulps (its last update x / (x + y e^δ) rounds
        // three times), so the tail can be off by the density times 4 ulps of x (near
        // 1 an ulp is 1.1e-16, more than the whole tail when 1 - x is 1e-24).
        let params = [0.5, 1.0, 2.5, 10.0, 37.0, 300.0, 1e4, 1e5];
        let probs = [1e-12, 1e-6, 0.001, 0.025, 0.3, 0.5];
        let density = |a: f64, b: f64, x: f64| {
            if x <= 0.0 || x >= 1.0 {
                return f64::INFINITY;
            }
            (ln_front(a, b, x, 1.0 - x) - x.ln() - (1.0 - x).ln()).exp()
        };
        let ulp = |x: f64| f64::from_bits(x.to_bits() + 1) - x;
        for &a in &params {
            for &b in &params {
                for &p in &probs {
                    let x = beta_inc_inv(a, b, p);
                    let (l, _) = beta_inc_both(a, b, x);
                    let tol = 1e-12 * p + 4.0 * density(a, b, x) * ulp(x);
                    assert!((l - p).abs() <= tol, "lower a={a} b={b} p={p}: x={x} I={l}");
                    let x = beta_inc_inv_upper(a, b, p);
                    let (_, u) = beta_inc_both(a, b, x);
                    let tol = 1e-12 * p + 4.0 * density(a, b, x) * ulp(x);
                    assert!((u - p).abs() <= tol, "upper a={a} b={b} q={p}: x={x} Q={u}");
                }
            }
        }
    }

    #[test]
    fn edges() {
        assert_eq!(beta_inc_both(2.0, 3.0, 0.0), (0.0, 1.0));
        assert_eq!(beta_inc_both(2.0, 3.0, 1.0), (1.0, 0.0));
        assert_eq!(beta_inc_inv(2.0, 3.0, 0.0), 0.0);
        assert_eq!(beta_inc_inv(2.0, 3.0, 1.0), 1.0);
        assert_eq!(beta_inc_inv_upper(2.0, 3.0, 0.0), 1.0);
        assert_eq!(beta_inc_inv_upper(2.0, 3.0, 1.0), 0.0);
        assert!(beta_inc_inv(2.0, 3.0, 1.5).is_nan());
        // I_x(1, 1) = x: a few ulps, plus the ε·|ln x| that the exp(ln ...) of the
        // prefactor costs (2.4e-14 relative at x = 1e-300).
        for x in [1e-300_f64, 1e-10, 0.25, 0.5, 0.75] {
            let tol = (4.0 + x.ln().abs()) * EPS * x;
            assert!((beta_inc(1.0, 1.0, x) - x).abs() <= tol, "x = {x}");
        }
    }
}
