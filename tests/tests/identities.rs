//! Mathematical identities of the generated code: orthonormality by exact quadrature for the families that are
//! orthonormal, and the Gram matrices of the others (printed with `--nocapture`, summarized in
//! `docs/ACCURACY.md`).

mod common;

use common::tol;
use sfr_core::quadrature::SphereQuadrature;
use sfr_core::{Basis, Domain, Family};

/// Gram matrix `∫ B_i B_j w dω` of a basis by quadrature exact for its polynomial degree.
fn gram(basis: &Basis, weight: impl Fn([f64; 3]) -> f64) -> Vec<Vec<f64>> {
    let l = basis.degree() as usize;
    // Products of two degree-l functions are polynomials of degree <= 2l + 2 in z (after the √z factors pair
    // up) and band-limited to 2l in azimuth, except the modified Makhotkin basis, which is polynomial in z and
    // band-limited too; 2l + 4 Gauss nodes and 4l + 4 azimuths integrate them exactly.
    let quad = match basis.domain() {
        Domain::Sphere => SphereQuadrature::sphere(2 * l + 4, 4 * l + 4),
        Domain::UpperHemisphere => SphereQuadrature::hemisphere(2 * l + 4, 4 * l + 4),
    };
    let n = basis.len();
    let mut g = vec![vec![0.0; n]; n];
    let mut v = vec![0.0; n];
    for (d, w) in quad.dirs.iter().zip(&quad.weights) {
        basis.eval(*d, &mut v).unwrap();
        let w = w * weight(*d);
        for (row, vi) in g.iter_mut().zip(&v) {
            for (cell, vj) in row.iter_mut().zip(&v) {
                *cell += w * vi * vj;
            }
        }
    }
    g
}

fn max_off_identity(g: &[Vec<f64>]) -> (f64, f64) {
    let mut diag: f64 = 0.0;
    let mut off: f64 = 0.0;
    for (i, row) in g.iter().enumerate() {
        for (j, &x) in row.iter().enumerate() {
            if i == j {
                diag = diag.max((x - 1.0).abs());
            } else {
                off = off.max(x.abs());
            }
        }
    }
    (diag, off)
}

#[test]
fn orthonormal_families_are_orthonormal_by_quadrature() {
    for family in Family::ALL.into_iter().filter(|f| f.is_orthonormal()) {
        let degrees: Vec<u32> = family
            .fixed_degree()
            .map_or_else(|| (0..=10).collect(), |d| vec![d]);
        for degree in degrees {
            let basis = Basis::new(family, degree).unwrap();
            let (diag, off) = max_off_identity(&gram(&basis, |_| 1.0));
            assert!(
                diag < tol::GRAM_F64 && off < tol::GRAM_F64,
                "{family} L={degree}: |diag-1| {diag:e}, off {off:e}"
            );
        }
    }
}

#[test]
fn non_orthogonal_families_have_unit_norms_or_documented_gram() {
    // Makhotkin and its modification are unit-norm by construction but not orthogonal in solid angle.
    for family in [Family::Makhotkin, Family::MakhotkinModified] {
        let basis = Basis::new(family, 8).unwrap();
        let (diag, off) = max_off_identity(&gram(&basis, |_| 1.0));
        println!("{family} L=8: max |diag - 1| = {diag:.2e}, max |off-diagonal| = {off:.3}");
        assert!(diag < tol::GRAM_F64, "{family} norms");
        assert!(off > 0.1, "{family} is documented as non-orthogonal");
    }
    // The generalized H basis: neither unit-norm nor orthogonal beyond H6 (seed's definition, HSH constants).
    let basis = Basis::new(Family::HBasis, 8).unwrap();
    let (diag, off) = max_off_identity(&gram(&basis, |_| 1.0));
    println!("hbasis L=8: max |diag - 1| = {diag:.3}, max |off-diagonal| = {off:.3}");
    assert!(diag > 0.01 && off > 0.01);
}

#[test]
fn makhotkin_is_orthogonal_under_the_cosine_measure() {
    for degree in [3, 6, 10] {
        let basis = Basis::new(Family::Makhotkin, degree).unwrap();
        let g = gram(&basis, |d| d[2]);
        let off = g
            .iter()
            .enumerate()
            .flat_map(|(i, row)| {
                row.iter()
                    .enumerate()
                    .filter(move |(j, _)| *j != i)
                    .map(|(_, x)| x.abs())
            })
            .fold(0.0, f64::max);
        assert!(
            off < tol::GRAM_F64,
            "makhotkin L={degree}: cosine-weighted off-diagonal {off:e}"
        );
    }
}
