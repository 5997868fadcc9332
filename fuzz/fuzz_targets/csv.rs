//! `sfr_io::samples::read_csv_with` of arbitrary bytes: never a panic; on success a validated sample set (unit
//! directions, finite values, finite weights >= 0 not all zero, 1 to 4 channels); a line beyond the limit is
//! `LineTooLong`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sfr_io::samples::CsvError;

fuzz_target!(|data: &[u8]| {
    match sfr_io::samples::read_csv_with(data, &sfr_fuzz::LIMITS) {
        Ok(s) => {
            assert!(s.len() > 0 && (1..=4).contains(&s.channels()));
            assert_eq!(s.values().len(), s.len() * s.channels());
            assert_eq!(s.weights().len(), s.len());
            for d in s.dirs() {
                let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                assert!((n - 1.0).abs() < 1e-12, "{d:?}");
            }
            assert!(s.values().iter().all(|v| v.is_finite()));
            assert!(s.weights().iter().all(|w| w.is_finite() && *w >= 0.0));
            assert!(s.weights().iter().any(|w| *w > 0.0));
        }
        Err(CsvError::LineTooLong {
            line,
            max_line_bytes,
        }) => {
            assert!(line >= 1 && max_line_bytes == sfr_fuzz::LIMITS.max_line_bytes);
            assert!(data.len() > max_line_bytes);
        }
        Err(e) => assert!(!e.to_string().contains('\n')),
    }
});
