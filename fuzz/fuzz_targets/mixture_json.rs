//! `Mixture::parse_model` of arbitrary text: never a panic; on success weights that sum to 1, finite
//! non-negative densities at the lobes' axes and at fixed directions, and finite unit samples.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sfr_core::mixture::{Mixture, WEIGHT_SUM_TOLERANCE};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match sfr_io::mixture::parse(text) {
        Ok(model) => {
            let m: Mixture = model.mixture;
            assert!(!m.is_empty());
            let sum: f64 = m.weights.iter().sum();
            assert!((sum - 1.0).abs() <= WEIGHT_SUM_TOLERANCE);
            let mut dirs = vec![
                [0.0, 0.0, 1.0],
                [1.0, 0.0, 0.0],
                [0.0, 0.6, -0.8],
                [1e300, -1e300, 1e-300],
            ];
            dirs.extend(m.lobes.iter().map(|l| l.frame.axis));
            for d in dirs {
                let p = m.pdf(d);
                assert!(p.is_finite() && p >= 0.0, "pdf {p} at {d:?}");
            }
            for u in [[0.0, 0.0, 0.0], [0.5, 0.25, 0.75], [0.999, 0.999_999, 1e-9]] {
                let (d, p) = m.sample(u);
                let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                assert!((n - 1.0).abs() < 1e-9, "sample {d:?} of {u:?}");
                assert!(p.is_finite() && p >= 0.0, "pdf {p} of sample {d:?}");
            }
            let mut out = [0.0; 4];
            m.value_channels([0.0, 0.0, 1.0], &mut out);
        }
        Err(e) => assert!(!e.to_string().contains('\n')),
    }
});
