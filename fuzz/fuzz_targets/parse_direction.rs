//! `parse_direction` of arbitrary text: never a panic; on success a finite unit vector; an error message is
//! one short line; and the CSV reader accepts the same text as a row's direction exactly when the parser does.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sfr_core::{parse_direction, unit_direction};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let parsed = parse_direction(text);
    match &parsed {
        Ok(d) => {
            assert!(d.iter().all(|c| c.is_finite()));
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            assert!((n - 1.0).abs() < 4.0 * f64::EPSILON, "{d:?}");
            // the rule is idempotent (to rounding)
            let again = unit_direction(*d).expect("a unit vector is a direction");
            assert!(
                (0..3).all(|k| (again[k] - d[k]).abs() <= 4.0 * f64::EPSILON),
                "{d:?} {again:?}"
            );
        }
        Err(e) => {
            let message = e.to_string();
            assert!(
                message.chars().count() < 200 && !message.contains(['\n', '\r']),
                "{message}"
            );
        }
    }
    if !text.contains(['\n', '\r']) {
        let csv = format!("x,y,z,value\n{text},1\n");
        let from_csv = sfr_io::samples::read_csv(csv.as_bytes());
        assert_eq!(
            from_csv.is_ok(),
            parsed.is_ok(),
            "{text:?}: {from_csv:?} {parsed:?}"
        );
    }
});
