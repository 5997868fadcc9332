//! The lobe snippets the mixture shaders are printed from, run on the CPU: their densities and samples agree
//! with `sfr_core::lobes` for all six kinds (f64 arithmetic; f32 errors are printed).

use sfr_core::lobes::{Frame, Lobe, LobeKind};
use sfr_shader::mixture::{pdf_cpu, sample_cpu};

/// Sharpness values across each kind's range.
fn sharpness(kind: LobeKind) -> Vec<[f64; 2]> {
    match kind {
        LobeKind::Beckmann => vec![[0.01; 2], [0.2; 2], [1.0; 2], [30.0; 2]],
        LobeKind::BeckmannAniso => vec![[1.0, 1.0], [10.0, 100.0], [400.0, 50.0], [1e4, 3.0]],
        LobeKind::CosineAniso => vec![[0.0, 0.0], [10.0, 100.0], [400.0, 50.0], [2.0, 2e4]],
        _ => vec![[0.0; 2], [0.01; 2], [2.0; 2], [300.0; 2], [1e4; 2]],
    }
}

/// Unit local directions: a Fibonacci sphere plus the pole and the horizon.
fn locals() -> Vec<[f64; 3]> {
    let n = 400;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut out = vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.6, 0.8]];
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        out.push([
            r * (golden * i as f64).cos(),
            r * (golden * i as f64).sin(),
            z,
        ]);
    }
    out
}

/// The density snippet at f64 matches `Lobe::pdf` to 1e-9 relative everywhere, up to 1e-20 of the lobe's
/// normalization `e^c` (at the horizon `cos^λ θ` is `e^{-69 λ}` in the shader, 0 in the lobes): the same
/// formulas, `ln cos θ` by `log` instead of `ln_1p` (a few ulps of `ln cos θ`, times the sharpness).
#[test]
fn pdf_snippets_match_the_lobes() {
    let frame = Frame::new([0.0, 0.6, 0.8], [1.0, 0.0, 0.0]).unwrap();
    for kind in LobeKind::ALL {
        let cpu = pdf_cpu(kind).unwrap();
        let mut worst32 = 0.0f64;
        for s in sharpness(kind) {
            let lobe = Lobe::new(kind, frame, s).unwrap();
            let c = lobe.ln_normalization();
            for l in locals() {
                let want = lobe.pdf(frame.to_world(l));
                let inputs = [l[0], l[1], l[2], l[0] * l[0] + l[1] * l[1], c, s[0], s[1]];
                let mut got = [0.0];
                cpu.run_rounded(&inputs, &|v| v, &mut got);
                let e = (got[0] - want).abs();
                assert!(
                    e <= 1e-9 * want + 1e-20 * c.exp(),
                    "{kind} {s:?} at {l:?}: snippet {} vs lobe {want}",
                    got[0]
                );
                let mut got32 = [0.0];
                cpu.run_rounded(&inputs, &|v| v as f32 as f64, &mut got32);
                if want > 1e-30 {
                    worst32 = worst32.max((got32[0] - want).abs() / want);
                }
            }
        }
        eprintln!("{kind}: f32 density, largest relative error {worst32:.2e}");
    }
}

/// The sampling snippet at f64 gives `Lobe::sample`'s direction (in the lobe's frame) to 1e-7 (the
/// `sqrt((1 - z)(1 + z))` of `sin θ` near the pole, where the lobes use `exp_m1`).
#[test]
fn sample_snippets_match_the_lobes() {
    let frame = Frame::new([0.6, 0.0, 0.8], [0.0, 1.0, 0.0]).unwrap();
    for kind in LobeKind::ALL {
        let cpu = sample_cpu(kind).unwrap();
        for s in sharpness(kind) {
            // vMF and Gaussian A below 1e-4 take the limit; Rust only below 1e-300
            if matches!(kind, LobeKind::Vmf | LobeKind::GaussianA) && s[0] > 0.0 && s[0] < 1e-3 {
                continue;
            }
            let lobe = Lobe::new(kind, frame, s).unwrap();
            for i in 0..50 {
                for j in 0..20 {
                    let u = [(i as f64 + 0.5) / 50.0, (j as f64 + 0.25) / 20.0];
                    let want = frame.to_local(lobe.sample(u));
                    let mut o = [0.0; 4];
                    cpu.run_rounded(&[u[0], u[1], s[0], s[1]], &|v| v, &mut o);
                    let got = [o[3] * o[0], o[3] * o[1], o[2]];
                    for k in 0..3 {
                        assert!(
                            (got[k] - want[k]).abs() <= 1e-7,
                            "{kind} {s:?} u={u:?}: snippet {got:?} vs lobe {want:?}"
                        );
                    }
                }
            }
        }
    }
}
