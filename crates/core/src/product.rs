//! Products of SH expansions through real Gaunt coefficients `G_ijk = ∫ y_i y_j y_k dω`.
//!
//! `(f g)_k = Σ_ij G_ijk f_i g_j`. The product of degrees `L1` and `L2` has degree `L1 + L2`; asking for that
//! degree gives the exact product, a lower one its orthogonal projection (truncation). The coefficients are
//! computed by a product quadrature that integrates the triple product exactly (Gauss-Legendre in z with
//! `⌈(L1+L2+L3)/2⌉ + 1` nodes times `L1 + L2 + L3 + 1` uniform azimuths), only for the triples the selection
//! rules allow (`|l1 - l2| <= l3 <= l1 + l2`, `l1 + l2 + l3` even, `|m3| = |m1| + |m2|` or `||m1| - |m2||`),
//! and kept in a sparse table cached per `(L1, L2, L3)`. Factors are limited to degree
//! [`MAX_PRODUCT_DEGREE`] = 8: the table of `(8, 8, 16)` costs `O(n1 n2 L3 · nodes)` ≈ 1e8 multiply-adds to
//! build (the cost grows like `L⁷`; degree 16 would take minutes).
//!
//! ```
//! use sfr_core::product::sh_product;
//! // the constant y_00 = 1/√(4π) times itself is 1/(4π) = y_00 / √(4π)
//! let h = sh_product(&[1.0], 0, &[1.0], 0, 0)?;
//! assert!((h[0] - 1.0 / (4.0 * std::f64::consts::PI).sqrt()).abs() < 1e-15);
//! # Ok::<(), sfr_core::product::ProductError>(())
//! ```

use crate::basis::Basis;
use crate::family::Family;
use crate::quadrature::SphereQuadrature;
use core::fmt;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// The highest degree of each factor (the result is at most `2 · MAX_PRODUCT_DEGREE`).
pub const MAX_PRODUCT_DEGREE: u32 = 8;

/// Why a product could not be formed.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ProductError {
    /// A factor's degree is above [`MAX_PRODUCT_DEGREE`], or the result degree above `L1 + L2`.
    DegreeTooHigh {
        /// The degree asked for.
        degree: u32,
        /// The highest accepted.
        max: u32,
    },
    /// A coefficient slice does not have `(L+1)²` entries for its stated degree.
    CoefficientCount {
        /// The stated degree.
        degree: u32,
        /// The length given.
        len: usize,
    },
}

impl fmt::Display for ProductError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ProductError::DegreeTooHigh { degree, max } => {
                write!(f, "product degree {degree} is above the supported {max}")
            }
            ProductError::CoefficientCount { degree, len } => write!(
                f,
                "{len} coefficients are not an SH expansion of degree {degree} ({} expected)",
                (degree + 1) * (degree + 1)
            ),
        }
    }
}

impl std::error::Error for ProductError {}

/// The nonzero real Gaunt coefficients `(i, j, k, G_ijk)` with `i < (L1+1)²`, `j < (L2+1)²`, `k < (L3+1)²`.
#[derive(Debug)]
pub struct GauntTable {
    /// The entries, by `k` then `i` then `j`.
    pub entries: Vec<(u32, u32, u32, f64)>,
}

type Cache = Mutex<HashMap<(u32, u32, u32), Arc<GauntTable>>>;

/// The table for factors of degrees `l1`, `l2` and a result of degree `l3` (computed once, then cached).
pub fn gaunt_table(l1: u32, l2: u32, l3: u32) -> Result<Arc<GauntTable>, ProductError> {
    for d in [l1, l2] {
        if d > MAX_PRODUCT_DEGREE {
            return Err(ProductError::DegreeTooHigh {
                degree: d,
                max: MAX_PRODUCT_DEGREE,
            });
        }
    }
    if l3 > l1 + l2 {
        return Err(ProductError::DegreeTooHigh {
            degree: l3,
            max: l1 + l2,
        });
    }
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(t) = cache
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get(&(l1, l2, l3))
    {
        return Ok(Arc::clone(t));
    }
    let table = Arc::new(compute(l1, l2, l3));
    cache
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert((l1, l2, l3), Arc::clone(&table));
    Ok(table)
}

fn compute(l1: u32, l2: u32, l3: u32) -> GauntTable {
    let top = l1.max(l2).max(l3);
    let total = (l1 + l2 + l3) as usize;
    let q = SphereQuadrature::sphere(total.div_ceil(2) + 1, total + 1);
    let basis = Basis::new(Family::Sh, top).expect("degree <= 32");
    let n = basis.len();
    // values[node][k]
    let mut values = vec![0.0; q.len() * n];
    for (d, row) in q.dirs.iter().zip(values.chunks_exact_mut(n)) {
        basis.eval_unit(*d, row);
    }
    let lm = |k: usize| {
        let l = k.isqrt();
        (l as i64, k as i64 - (l * l + l) as i64)
    };
    let mut entries = Vec::new();
    for k in 0..((l3 + 1) * (l3 + 1)) as usize {
        let (lk, mk) = lm(k);
        for i in 0..((l1 + 1) * (l1 + 1)) as usize {
            let (li, mi) = lm(i);
            for j in 0..((l2 + 1) * (l2 + 1)) as usize {
                let (lj, mj) = lm(j);
                if lk < (li - lj).abs() || lk > li + lj || (li + lj + lk) % 2 == 1 {
                    continue;
                }
                let (a, b, c) = (mi.abs(), mj.abs(), mk.abs());
                if c != a + b && c != (a - b).abs() {
                    continue;
                }
                let g: f64 = values
                    .chunks_exact(n)
                    .zip(&q.weights)
                    .map(|(v, w)| w * v[i] * v[j] * v[k])
                    .sum();
                if g.abs() > 1e-15 {
                    entries.push((i as u32, j as u32, k as u32, g));
                }
            }
        }
    }
    GauntTable { entries }
}

/// The product of SH expansions `f` (degree `l1`) and `g` (degree `l2`), truncated to degree `l3 <= l1 + l2`
/// (exact when `l3 = l1 + l2`).
pub fn sh_product(
    f: &[f64],
    l1: u32,
    g: &[f64],
    l2: u32,
    l3: u32,
) -> Result<Vec<f64>, ProductError> {
    for (c, l) in [(f, l1), (g, l2)] {
        if c.len() != ((l + 1) * (l + 1)) as usize {
            return Err(ProductError::CoefficientCount {
                degree: l,
                len: c.len(),
            });
        }
    }
    let table = gaunt_table(l1, l2, l3)?;
    let mut h = vec![0.0; ((l3 + 1) * (l3 + 1)) as usize];
    for &(i, j, k, gv) in &table.entries {
        h[k as usize] += gv * f[i as usize] * g[j as usize];
    }
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn product_evaluates_to_the_pointwise_product() {
        let mut seed = 3u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for (l1, l2) in [(1, 1), (2, 3), (4, 4), (6, 2)] {
            let n = |l: u32| ((l + 1) * (l + 1)) as usize;
            let f: Vec<f64> = (0..n(l1)).map(|_| 2.0 * rand() - 1.0).collect();
            let g: Vec<f64> = (0..n(l2)).map(|_| 2.0 * rand() - 1.0).collect();
            let h = sh_product(&f, l1, &g, l2, l1 + l2).unwrap();
            let (b1, b2, b3) = (
                Basis::new(Family::Sh, l1).unwrap(),
                Basis::new(Family::Sh, l2).unwrap(),
                Basis::new(Family::Sh, l1 + l2).unwrap(),
            );
            let ev = |b: &Basis, c: &[f64], d: [f64; 3]| {
                let mut v = vec![0.0; b.len()];
                b.eval(d, &mut v).unwrap();
                c.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>()
            };
            for _ in 0..30 {
                let z = 2.0 * rand() - 1.0;
                let p = 2.0 * PI * rand();
                let s = (1.0 - z * z).sqrt();
                let d = [s * p.cos(), s * p.sin(), z];
                let (fg, hv) = (ev(&b1, &f, d) * ev(&b2, &g, d), ev(&b3, &h, d));
                assert!((fg - hv).abs() < 1e-13, "L = {l1}, {l2}: {fg} vs {hv}");
            }
            // truncation to a lower degree is the projection: its coefficients are the leading ones
            let t = sh_product(&f, l1, &g, l2, l1.max(l2)).unwrap();
            assert!(t.iter().zip(&h).all(|(a, b)| (a - b).abs() < 1e-14));
        }
    }

    #[test]
    fn known_gaunt_values() {
        let t = gaunt_table(2, 2, 4).unwrap();
        let get = |i: u32, j: u32, k: u32| {
            t.entries
                .iter()
                .find(|e| (e.0, e.1, e.2) == (i, j, k))
                .map_or(0.0, |e| e.3)
        };
        // G(i, j, 00) = δ_ij / √(4π)
        let c = 1.0 / (4.0 * PI).sqrt();
        for i in 0..9 {
            for j in 0..9 {
                let want = if i == j { c } else { 0.0 };
                assert!((get(i, j, 0) - want).abs() < 1e-15, "({i}, {j})");
            }
        }
        // ∫ y_10 y_10 y_20 = (1/√π) / √5 · ... closed form 2/√(20π) = 1/√(5π)
        assert!((get(2, 2, 6) - 1.0 / (5.0 * PI).sqrt()).abs() < 1e-15);
        assert!(gaunt_table(9, 1, 2).is_err());
        assert!(gaunt_table(2, 2, 5).is_err());
        assert!(sh_product(&[1.0; 3], 1, &[1.0; 4], 1, 2).is_err());
    }
}
