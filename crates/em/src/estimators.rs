//! One-dimensional parameter estimators: the inverse of the mean-resultant-length function of the von
//! Mises-Fisher distribution and of the mean-`sin²θ` function of the seed's Gaussian A (`docs/EM.md`).
//!
//! ```
//! use sfr_em::estimators::{gaussian_a_lambda, gaussian_a_mean_sin2, vmf_kappa, vmf_mean_cos};
//! let k = vmf_kappa(vmf_mean_cos(25.0));
//! assert!((k / 25.0 - 1.0).abs() < 1e-12);
//! let l = gaussian_a_lambda(gaussian_a_mean_sin2(4.0));
//! assert!((l / 4.0 - 1.0).abs() < 1e-12);
//! ```

/// The largest concentration the solvers return (above the range of every lobe kind).
pub const MAX_SHARPNESS: f64 = 1e300;

/// `A₃(κ) = coth κ - 1/κ`, the mean cosine `E[cos θ]` of a vMF lobe of concentration `κ >= 0` (0 at κ = 0),
/// accurate to a few ulps for every κ (series below 1e-2, `expm1` form above).
pub fn vmf_mean_cos(k: f64) -> f64 {
    if k <= 0.0 {
        0.0
    } else if k < 1e-2 {
        let k2 = k * k;
        k / 3.0 * (1.0 - k2 / 15.0 * (1.0 - 2.0 * k2 / 21.0 * (1.0 - k2 * 3.0 / 20.0)))
    } else {
        // coth κ = 1 + 2 e^{-2κ} / (1 - e^{-2κ})
        let e = (-2.0 * k).exp();
        1.0 + 2.0 * e / -(-2.0 * k).exp_m1() - 1.0 / k
    }
}

/// `A₃'(κ) = 1/κ² - 1/sinh²κ` (> 0), stable at both ends.
fn vmf_mean_cos_derivative(k: f64) -> f64 {
    if k < 1e-2 {
        let k2 = k * k;
        1.0 / 3.0 - k2 / 15.0 + 2.0 * k2 * k2 / 189.0
    } else {
        // 1/sinh²κ = 4 e^{-2κ} / (1 - e^{-2κ})²
        let e = (-2.0 * k).exp();
        let d = -(-2.0 * k).exp_m1();
        1.0 / (k * k) - 4.0 * e / (d * d)
    }
}

/// Banerjee et al. 2005's closed-form approximation `κ ≈ r (3 - r²) / (1 - r²)` of the vMF concentration from
/// the mean resultant length `r` (3 dimensions); `∞` at `r = 1`.
pub fn vmf_kappa_banerjee(r: f64) -> f64 {
    let r = r.clamp(0.0, 1.0);
    r * (3.0 - r * r) / ((1.0 - r) * (1.0 + r))
}

/// The maximum-likelihood vMF concentration: the solution `κ` of `A₃(κ) = r` for a mean resultant length
/// `r` (clamped to `[0, 1]`; `r = 0` gives 0, `r = 1` gives [`MAX_SHARPNESS`]). Starts at Banerjee's
/// approximation and refines by safeguarded Newton steps (bisection inside a bracket when a step leaves it).
pub fn vmf_kappa(r: f64) -> f64 {
    if r.is_nan() || r <= 0.0 {
        return 0.0;
    }
    if r >= 1.0 {
        return MAX_SHARPNESS;
    }
    // A₃ is increasing; A₃(κ) < 1 - 1/κ + 2e^{-2κ} .. so κ in (0, 1/(1-r) + 1]; A₃(κ) <= κ/3 so κ >= 3r
    let mut lo = 3.0 * r;
    let mut hi = 1.0 / (1.0 - r) + 1.0;
    let x = vmf_kappa_banerjee(r).clamp(lo, hi);
    solve_increasing(
        vmf_mean_cos,
        vmf_mean_cos_derivative,
        r,
        x,
        &mut lo,
        &mut hi,
    )
}

/// Safeguarded Newton for `g(x) = target`, `g` increasing on `[lo, hi]` with the solution inside.
fn solve_increasing(
    g: impl Fn(f64) -> f64,
    dg: impl Fn(f64) -> f64,
    target: f64,
    start: f64,
    lo: &mut f64,
    hi: &mut f64,
) -> f64 {
    let mut x = start;
    for _ in 0..100 {
        let f = g(x) - target;
        if f == 0.0 {
            return x;
        }
        if f < 0.0 {
            *lo = x;
        } else {
            *hi = x;
        }
        let d = dg(x);
        let mut next = x - f / d;
        if !(next > *lo && next < *hi && next.is_finite()) {
            next = 0.5 * (*lo + *hi);
        }
        if (next - x).abs() <= 4.0 * f64::EPSILON * x.abs() || *hi - *lo <= f64::EPSILON * *hi {
            return next;
        }
        x = next;
    }
    x
}

/// `G(λ) = 1/λ - 1/(e^λ - 1) = (e^λ - λ - 1)/(λ e^λ - λ)`, the mean `sin²θ` of a Gaussian A lobe of parameter
/// `λ >= 0` (the left side of the seed's equation (1)); `1/2` at λ = 0, `~1/λ` for large λ.
pub fn gaussian_a_mean_sin2(l: f64) -> f64 {
    if l <= 0.0 {
        0.5
    } else if l < 5e-2 {
        // 1/(e^λ - 1) = 1/λ - 1/2 + λ/12 - λ³/720 + λ⁵/30240 - λ⁷/1209600 + ...
        let l2 = l * l;
        0.5 - l / 12.0 * (1.0 - l2 / 60.0 * (1.0 - l2 / 42.0 * (1.0 - l2 / 40.0)))
    } else {
        1.0 / l - 1.0 / l.exp_m1()
    }
}

/// `G'(λ) = -1/λ² + e^λ/(e^λ - 1)²` (< 0).
fn gaussian_a_mean_sin2_derivative(l: f64) -> f64 {
    if l < 5e-2 {
        let l2 = l * l;
        -1.0 / 12.0 + l2 / 240.0 - l2 * l2 / 6048.0
    } else {
        let d = -(-l).exp_m1();
        -1.0 / (l * l) + (-l).exp() / (d * d)
    }
}

/// The seed's closed-form approximation of the Gaussian A parameter from `r` = the weighted mean `sin²θ`,
/// **as intended**: `λ' = (1 - 8r³)/r`. The seed prints `(1 - 8r²)/r` (a typo: that form is negative for
/// `r > 0.354` and misses the seed's own error figures by orders of magnitude; `docs/EM.md`).
pub fn gaussian_a_lambda_seed(r: f64) -> f64 {
    let r = r.clamp(0.0, 0.5);
    (1.0 - 8.0 * r * r * r) / r
}

/// The seed's equation (2) exactly as printed, `(1 - 8r²)/r`; kept to document the typo.
pub fn gaussian_a_lambda_seed_as_printed(r: f64) -> f64 {
    (1.0 - 8.0 * r * r) / r
}

/// The maximum-likelihood Gaussian A parameter: the solution `λ` of `G(λ) = r` (the seed's equation (1)) for a
/// weighted mean `sin²θ` `r` (`r >= 1/2` gives 0, `r <= 0` gives [`MAX_SHARPNESS`]); starts at the seed's
/// approximation and refines by safeguarded Newton steps in the bracket `[0, 1/r]` (`G(λ) < 1/λ`).
pub fn gaussian_a_lambda(r: f64) -> f64 {
    if r.is_nan() || r >= 0.5 {
        return 0.0;
    }
    if r <= 0.0 {
        return MAX_SHARPNESS;
    }
    // solve -G(λ) = -r, increasing
    let mut lo = 0.0;
    let mut hi = 1.0 / r;
    let x = gaussian_a_lambda_seed(r).clamp(0.0, hi);
    solve_increasing(
        |l| -gaussian_a_mean_sin2(l),
        |l| -gaussian_a_mean_sin2_derivative(l),
        -r,
        x,
        &mut lo,
        &mut hi,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log_grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        (0..=n).map(move |i| lo * (hi / lo).powf(i as f64 / n as f64))
    }

    /// The seed's figures: maximum relative deviation 2.64 % at λ = 4, 0.16 % at λ = 0.5, 8e-9 at λ = 1000,
    /// reproduced by `(1 - 8r³)/r` and not by the printed `(1 - 8r²)/r`.
    #[test]
    fn gaussian_a_seed_figures() {
        let dev = |f: fn(f64) -> f64, l: f64| (f(gaussian_a_mean_sin2(l)) - l).abs() / l;
        let (mut worst, mut at) = (0.0, 0.0);
        for l in log_grid(1e-3, 1e4, 200_000) {
            let e = dev(gaussian_a_lambda_seed, l);
            if e > worst {
                (worst, at) = (e, l);
            }
        }
        assert!((worst - 0.0264).abs() < 5e-5, "max {worst} at {at}");
        assert!((at - 4.0).abs() < 0.05, "max at {at}");
        assert!((dev(gaussian_a_lambda_seed, 4.0) - 0.0264).abs() < 5e-5);
        assert!((dev(gaussian_a_lambda_seed, 0.5) - 0.0016).abs() < 5e-5);
        let e1000 = dev(gaussian_a_lambda_seed, 1000.0);
        assert!((e1000 / 8e-9 - 1.0).abs() < 0.01, "{e1000}");
        // as printed: 38 % at 4, 397 % at 0.5, 8e-6 at 1000
        assert!(dev(gaussian_a_lambda_seed_as_printed, 4.0) > 0.3);
        assert!(dev(gaussian_a_lambda_seed_as_printed, 0.5) > 3.0);
        assert!(dev(gaussian_a_lambda_seed_as_printed, 1000.0) > 7e-6);
    }

    /// The refined Gaussian A estimator: worst relative error over λ in [1e-3, 1e4] below 1e-11 (the limit set
    /// by rounding `r` near its flat end r → 1/2, where dλ/dr = -12).
    #[test]
    fn gaussian_a_refined_accuracy() {
        let mut worst: f64 = 0.0;
        for l in log_grid(1e-3, 1e4, 20_000) {
            let e = (gaussian_a_lambda(gaussian_a_mean_sin2(l)) - l).abs() / l;
            worst = worst.max(e);
        }
        assert!(worst < 1e-11, "{worst}");
        for l in log_grid(1.0, 1e4, 1000) {
            let e = (gaussian_a_lambda(gaussian_a_mean_sin2(l)) - l).abs() / l;
            assert!(e < 1e-14, "{l}: {e}");
        }
        assert_eq!(gaussian_a_lambda(0.5), 0.0);
        assert_eq!(gaussian_a_lambda(0.7), 0.0);
        assert_eq!(gaussian_a_lambda(0.0), MAX_SHARPNESS);
        assert_eq!(gaussian_a_lambda(f64::NAN), 0.0);
        // G(λ) against the closed form where it has no cancellation
        for l in [0.07f64, 1.0, 10.0, 700.0, 1e5] {
            let exact = (l.exp_m1() - l) / (l * l.exp_m1());
            if exact.is_finite() {
                assert!((gaussian_a_mean_sin2(l) / exact - 1.0).abs() < 1e-14);
            }
        }
        // series and closed form meet at 5e-2
        let a = gaussian_a_mean_sin2(5e-2 * (1.0 - 1e-15));
        let b = 1.0 / 5e-2 - 1.0 / 5e-2f64.exp_m1();
        assert!((a - b).abs() < 1e-15);
        let d = |l: f64| (gaussian_a_mean_sin2(l + 1e-6) - gaussian_a_mean_sin2(l - 1e-6)) / 2e-6;
        for l in [0.01, 0.049, 0.051, 1.0, 30.0] {
            assert!((gaussian_a_mean_sin2_derivative(l) / d(l) - 1.0).abs() < 1e-6);
        }
    }

    /// vMF: Banerjee's approximation is off by up to a few percent; the Newton refinement inverts A₃ to 2e-11 over
    /// κ in [1e-3, 1e4] (the conditioning limit: `dκ/κ = κ dr` near r = 1, with `r` rounded to a few ulps).
    #[test]
    fn vmf_kappa_accuracy() {
        let (mut worst_b, mut worst): (f64, f64) = (0.0, 0.0);
        for k in log_grid(1e-3, 1e4, 20_000) {
            let r = vmf_mean_cos(k);
            worst_b = worst_b.max((vmf_kappa_banerjee(r) - k).abs() / k);
            worst = worst.max((vmf_kappa(r) - k).abs() / k);
        }
        assert!(worst_b > 0.01 && worst_b < 0.1, "{worst_b}");
        assert!(worst < 2e-11, "{worst}");
        assert_eq!(vmf_kappa(0.0), 0.0);
        assert_eq!(vmf_kappa(-0.1), 0.0);
        assert_eq!(vmf_kappa(1.0), MAX_SHARPNESS);
        assert_eq!(vmf_kappa(f64::NAN), 0.0);
        for k in [1e-2f64 * (1.0 - 1e-15), 0.5, 3.0, 40.0] {
            let exact = 1.0 / k.tanh() - 1.0 / k;
            // the reference loses ~log10(3/κ²) digits to cancellation
            assert!((vmf_mean_cos(k) / exact - 1.0).abs() < 1e-11, "{k}");
        }
        let d = |k: f64| (vmf_mean_cos(k + 1e-6) - vmf_mean_cos(k - 1e-6)) / 2e-6;
        for k in [0.005, 0.011, 1.0, 30.0] {
            assert!((vmf_mean_cos_derivative(k) / d(k) - 1.0).abs() < 1e-6);
        }
    }
}
