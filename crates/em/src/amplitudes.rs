//! Amplitudes fitted to the function rather than to the density.
//!
//! EM places lobes so that the mixture is a good *density* for the effective weights `f_s w_s`; the amplitude it
//! leaves on component `i` is the density's mass, `scale · w_i`. The error a representation is judged by is the
//! solid-angle-weighted L2 distance to `f` itself, and for that the best amplitudes of fixed lobe shapes are the
//! solution of a small non-negative least-squares problem (docs/EM.md, "Amplitudes"):
//!
//! `min_{a >= 0} Σ_s w_s (Σ_i a_i p_i(d_s) - f_s)²`, i.e. `min_{a >= 0} ½ aᵀ G a - bᵀ a` with
//! `G_ij = Σ_s w_s p_i(d_s) p_j(d_s)` and `b_i = Σ_s w_s p_i(d_s) f_s`.
//!
//! [`fit_amplitudes`] solves it by the active-set method of Lawson and Hanson ("Solving Least Squares Problems",
//! 1974, ch. 23) on the Gram matrix scaled to unit diagonal, and keeps the starting amplitudes when they are no
//! worse, so its result is never worse than EM's own amplitudes on the samples it was given.
//!
//! ```
//! use sfr_core::Samples;
//! use sfr_core::lobes::LobeKind;
//! use sfr_em::{Components, EmOptions, fit_amplitudes, fit_mixture};
//! let dirs: Vec<[f64; 3]> = (0..200).map(|i| {
//!     let t = i as f64 * 0.031;
//!     [t.sin() * 0.3, t.cos() * 0.3, 1.0]
//! }).collect();
//! let values: Vec<f64> = dirs.iter().map(|d| 2.0 + d[0]).collect();
//! let samples = Samples::new(dirs, values, 1, None)?;
//! let em = fit_mixture(&samples, LobeKind::Vmf, &EmOptions { components: Components::Fixed(2), ..EmOptions::default() })?;
//! let refit = fit_amplitudes(&samples, &em.mixture)?;
//! assert!(refit.rmse <= refit.start_rmse);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::{EmError, luminance};
use rayon::prelude::*;
use sfr_core::Samples;
use sfr_core::lobes::PreparedLobe;
use sfr_core::mixture::Mixture;

/// Samples per parallel chunk of the Gram accumulation (partial sums are added in chunk order: deterministic).
const CHUNK: usize = 4096;

/// The result of [`fit_amplitudes`].
#[derive(Clone, Debug)]
pub struct AmplitudeFit {
    /// The mixture with the fitted amplitudes: `scale = Σ a_i`, `weights = a / Σ a` (a component whose amplitude
    /// is 0 keeps weight 0; when every amplitude is 0 the weights are the start's and the scale is 0); for samples
    /// of several channels also its colour ([`sfr_core::mixture::Colour`]) from
    /// [`AmplitudeFit::channel_amplitudes`].
    pub mixture: Mixture,
    /// The fitted amplitude of each component for the fitted target (the value itself for one channel, its
    /// [`luminance`] for several).
    pub amplitudes: Vec<f64>,
    /// Per channel, the non-negative least-squares amplitudes of each component fitted to that channel alone
    /// (`channel_amplitudes[c][i]`), with the same lobes: the colour of the mixture.
    pub channel_amplitudes: Vec<Vec<f64>>,
    /// Weighted RMSE of the fitted mixture against the target at the samples.
    pub rmse: f64,
    /// Weighted RMSE of the given mixture (EM's amplitudes) at the same samples.
    pub start_rmse: f64,
    /// Whether the start was kept because the solver's amplitudes were not better (then `rmse == start_rmse`).
    pub kept_start: bool,
}

/// Non-negative least-squares amplitudes of `mixture`'s lobes (their shapes and axes unchanged) for the samples'
/// values, weighted by the samples' weights (solid angles for image pixels); see the module docs.
///
/// Errors: [`EmError::InvalidOptions`] when the Gram matrix or the right-hand side is not finite (values or
/// weights so large that their products overflow).
pub fn fit_amplitudes(samples: &Samples, mixture: &Mixture) -> Result<AmplitudeFit, EmError> {
    let k = mixture.len();
    let c = samples.channels();
    let lobes: Vec<PreparedLobe> = mixture.lobes.iter().map(|l| l.prepared()).collect();
    let targets = c + usize::from(c > 1); // every channel, then the luminance when there are several
    let start: Vec<f64> = mixture.weights.iter().map(|w| w * mixture.scale).collect();
    let dirs = samples.dirs();
    let values = samples.values();
    let weights = samples.weights();
    let target = |s: usize, t: usize| -> f64 {
        let v = &values[s * c..(s + 1) * c];
        if t < c { v[t] } else { luminance(v) }
    };
    let lum = targets - 1; // the index of the target the mixture is fitted to
    // per chunk: G (upper triangle, row-major k×k), b (targets × k), Σ w, Σ w f² of the fitted target
    let partial: Vec<(Vec<f64>, Vec<f64>, f64, f64)> = (0..dirs.len())
        .into_par_iter()
        .step_by(CHUNK)
        .map(|s0| {
            let mut g = vec![0.0; k * k];
            let mut b = vec![0.0; targets * k];
            let (mut sw, mut swff) = (0.0, 0.0);
            let mut p = vec![0.0; k];
            for s in s0..(s0 + CHUNK).min(dirs.len()) {
                let w = weights[s];
                if w <= 0.0 {
                    continue;
                }
                for (pi, l) in p.iter_mut().zip(&lobes) {
                    *pi = l.ln_pdf_unit(dirs[s]).exp();
                }
                for i in 0..k {
                    let wp = w * p[i];
                    for j in i..k {
                        g[i * k + j] += wp * p[j];
                    }
                    for t in 0..targets {
                        b[t * k + i] += wp * target(s, t);
                    }
                }
                let f = target(s, lum);
                sw += w;
                swff += w * f * f;
            }
            (g, b, sw, swff)
        })
        .collect();
    let mut g = vec![0.0; k * k];
    let mut b = vec![0.0; targets * k];
    let (mut sw, mut swff) = (0.0, 0.0);
    for (pg, pb, psw, pswff) in &partial {
        g.iter_mut().zip(pg).for_each(|(a, x)| *a += x);
        b.iter_mut().zip(pb).for_each(|(a, x)| *a += x);
        sw += psw;
        swff += pswff;
    }
    for i in 0..k {
        for j in 0..i {
            g[i * k + j] = g[j * k + i];
        }
    }
    if !(g.iter().chain(&b).all(|v| v.is_finite()) && swff.is_finite() && sw > 0.0) {
        return Err(EmError::InvalidOptions(
            "amplitude fit: the weighted sums of values and lobe densities overflow".into(),
        ));
    }
    let solve = |t: usize| nnls_gram(&g, &b[t * k..(t + 1) * k], k);
    let channel_amplitudes: Vec<Vec<f64>> = (0..c).map(solve).collect();
    let fitted = if c > 1 {
        solve(lum)
    } else {
        channel_amplitudes[0].clone()
    };
    let b_lum = &b[lum * k..(lum + 1) * k];
    // SSE(a) = Σ w f² - 2 bᵀa + aᵀ G a; the comparison below is exact in the ordering that matters, the RMSE
    // reported is recomputed from the samples
    let objective = |a: &[f64]| -> f64 {
        let mut q = 0.0;
        for i in 0..k {
            let gi: f64 = (0..k).map(|j| g[i * k + j] * a[j]).sum();
            q += a[i] * (0.5 * gi - b_lum[i]);
        }
        q
    };
    let kept_start = !(objective(&fitted) < objective(&start));
    let amplitudes = if kept_start { start.clone() } else { fitted };
    // one pass for both RMSEs: each lobe's density is evaluated once per sample
    let parts: Vec<[f64; 3]> = (0..dirs.len())
        .into_par_iter()
        .step_by(CHUNK)
        .map(|s0| {
            let mut acc = [0.0; 3]; // squared errors of the start and of the fit, Σ w
            for s in s0..(s0 + CHUNK).min(dirs.len()) {
                let w = weights[s];
                if w <= 0.0 {
                    continue;
                }
                let (mut v_start, mut v_fit) = (0.0, 0.0);
                for ((l, a0), a1) in lobes.iter().zip(&start).zip(&amplitudes) {
                    if *a0 > 0.0 || *a1 > 0.0 {
                        let p = l.ln_pdf_unit(dirs[s]).exp();
                        v_start += a0 * p;
                        v_fit += a1 * p;
                    }
                }
                let f = target(s, lum);
                acc[0] += w * (v_start - f) * (v_start - f);
                acc[1] += w * (v_fit - f) * (v_fit - f);
                acc[2] += w;
            }
            acc
        })
        .collect();
    let [se_start, se_fit, w_sum] = parts
        .iter()
        .fold([0.0; 3], |t, p| [t[0] + p[0], t[1] + p[1], t[2] + p[2]]);
    let start_rmse = (se_start / w_sum).sqrt();
    let rmse = if kept_start {
        start_rmse
    } else {
        (se_fit / w_sum).sqrt()
    };
    let total: f64 = amplitudes.iter().sum();
    let mixture = if total > 0.0 {
        Mixture {
            kind: mixture.kind,
            weights: amplitudes.iter().map(|a| a / total).collect(),
            lobes: mixture.lobes.clone(),
            scale: total,
            colour: None,
        }
    } else {
        Mixture {
            scale: 0.0,
            colour: None,
            ..mixture.clone()
        }
    };
    // several channels: the colour, each channel's own amplitudes on the shared lobes
    let mixture = if c > 1 {
        let per_component: Vec<f64> = (0..k)
            .flat_map(|i| channel_amplitudes.iter().map(move |a| a[i]))
            .collect();
        mixture
            .with_colour(c, per_component)
            .map_err(|e| EmError::InvalidOptions(format!("amplitude fit: {e}")))?
    } else {
        mixture
    };
    Ok(AmplitudeFit {
        mixture,
        amplitudes,
        channel_amplitudes,
        rmse,
        start_rmse,
        kept_start,
    })
}

/// `argmin_{x >= 0} ½ xᵀ G x - bᵀ x` for a symmetric positive semi-definite `n×n` `G` (row-major), by
/// Lawson-Hanson's active-set iteration on `G` scaled to unit diagonal. Components with `G_ii = 0` (a lobe that
/// is zero at every sample) get 0.
pub fn nnls_gram(g: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    // scale: x = D y with D = diag(1/√G_ii), so the scaled Gram has unit diagonal
    let d: Vec<f64> = (0..n)
        .map(|i| {
            let gii = g[i * n + i];
            if gii > 0.0 { 1.0 / gii.sqrt() } else { 0.0 }
        })
        .collect();
    let gs: Vec<f64> = (0..n * n).map(|ij| g[ij] * d[ij / n] * d[ij % n]).collect();
    let bs: Vec<f64> = (0..n).map(|i| b[i] * d[i]).collect();
    let bmax = bs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = 1e-13 * bmax.max(f64::MIN_POSITIVE);
    let mut x = vec![0.0; n];
    let mut passive = vec![false; n];
    let gradient = |x: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|i| bs[i] - (0..n).map(|j| gs[i * n + j] * x[j]).sum::<f64>())
            .collect()
    };
    for _ in 0..3 * n + 3 {
        let w = gradient(&x);
        let enter = (0..n)
            .filter(|&i| !passive[i] && d[i] > 0.0 && w[i] > tol)
            .max_by(|&i, &j| w[i].total_cmp(&w[j]));
        let Some(j) = enter else { break };
        passive[j] = true;
        let mut inner = 0;
        loop {
            inner += 1;
            let z = solve_passive(&gs, &bs, &passive, n);
            if (0..n).all(|i| !passive[i] || z[i] > 0.0) {
                x = z;
                break;
            }
            // step from x towards z until the first passive component reaches 0
            let mut alpha = 1.0f64;
            for i in 0..n {
                if passive[i] && z[i] <= 0.0 {
                    let den = x[i] - z[i];
                    if den > 0.0 {
                        alpha = alpha.min(x[i] / den);
                    }
                }
            }
            for i in 0..n {
                x[i] += alpha * (z[i] - x[i]);
                if passive[i] && x[i] <= 1e-15 * (1.0 + x[i].abs()) {
                    passive[i] = false;
                    x[i] = 0.0;
                }
            }
            if inner > 3 * n || !passive.iter().any(|&p| p) {
                break;
            }
        }
    }
    x.iter().zip(&d).map(|(y, di)| (y * di).max(0.0)).collect()
}

/// The unconstrained minimizer over the passive set (zero elsewhere): Cholesky of the passive block with a
/// relative jitter of 1e-12 on its unit diagonal, so that duplicate lobes (a singular block) still solve.
fn solve_passive(g: &[f64], b: &[f64], passive: &[bool], n: usize) -> Vec<f64> {
    let idx: Vec<usize> = (0..n).filter(|&i| passive[i]).collect();
    let m = idx.len();
    let mut l = vec![0.0; m * m];
    for r in 0..m {
        for c in 0..=r {
            let mut s = g[idx[r] * n + idx[c]];
            if r == c {
                s += 1e-12;
            }
            for k in 0..c {
                s -= l[r * m + k] * l[c * m + k];
            }
            l[r * m + c] = if r == c {
                s.max(1e-300).sqrt()
            } else {
                s / l[c * m + c]
            };
        }
    }
    let mut y = vec![0.0; m];
    for r in 0..m {
        let s: f64 = (0..r).map(|k| l[r * m + k] * y[k]).sum();
        y[r] = (b[idx[r]] - s) / l[r * m + r];
    }
    for r in (0..m).rev() {
        let s: f64 = (r + 1..m).map(|k| l[k * m + r] * y[k]).sum();
        y[r] = (y[r] - s) / l[r * m + r];
    }
    let mut z = vec![0.0; n];
    for (r, &i) in idx.iter().enumerate() {
        z[i] = y[r];
    }
    z
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force over every support set: the NNLS optimum is the best feasible unconstrained solution on some
    /// support.
    fn brute(g: &[f64], b: &[f64], n: usize) -> f64 {
        let obj = |x: &[f64]| -> f64 {
            (0..n)
                .map(|i| x[i] * (0.5 * (0..n).map(|j| g[i * n + j] * x[j]).sum::<f64>() - b[i]))
                .sum()
        };
        let mut best = 0.0f64;
        for mask in 1u32..(1 << n) {
            let passive: Vec<bool> = (0..n).map(|i| mask >> i & 1 == 1).collect();
            let z = solve_passive(g, b, &passive, n);
            if z.iter().all(|&v| v >= 0.0) {
                best = best.min(obj(&z));
            }
        }
        best
    }

    #[test]
    fn nnls_matches_brute_force_on_random_problems() {
        let mut rng = sfr_core::rng::SplitMix64::new(7);
        for trial in 0..200 {
            let n = 1 + trial % 6;
            let rows = n + 3;
            let a: Vec<f64> = (0..rows * n).map(|_| rng.uniform() - 0.3).collect();
            let f: Vec<f64> = (0..rows).map(|_| rng.uniform() - 0.5).collect();
            let mut g = vec![0.0; n * n];
            let mut b = vec![0.0; n];
            for r in 0..rows {
                for i in 0..n {
                    b[i] += a[r * n + i] * f[r];
                    for j in 0..n {
                        g[i * n + j] += a[r * n + i] * a[r * n + j];
                    }
                }
            }
            let x = nnls_gram(&g, &b, n);
            assert!(x.iter().all(|&v| v >= 0.0));
            let obj: f64 = (0..n)
                .map(|i| x[i] * (0.5 * (0..n).map(|j| g[i * n + j] * x[j]).sum::<f64>() - b[i]))
                .sum();
            let want = brute(&g, &b, n);
            assert!(
                obj <= want + 1e-9 * want.abs().max(1e-12),
                "trial {trial}: {obj} > {want}"
            );
        }
    }

    #[test]
    fn duplicate_columns_and_zero_columns_solve() {
        // two identical columns and one that is zero everywhere
        let g = [2.0, 2.0, 0.0, 2.0, 2.0, 0.0, 0.0, 0.0, 0.0];
        let b = [4.0, 4.0, 0.0];
        let x = nnls_gram(&g, &b, 3);
        assert!((x[0] + x[1] - 2.0).abs() < 1e-9, "{x:?}");
        assert_eq!(x[2], 0.0);
    }
}
