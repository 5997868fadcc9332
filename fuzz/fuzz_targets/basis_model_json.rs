//! `BasisModel::from_json` of arbitrary text: never a panic; on success a model that validates, with
//! 1 to 4 channels of finite coefficients, one per function of its basis.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sfr_io::model::BasisModel;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match BasisModel::from_json(text) {
        Ok(model) => {
            let basis = model.validate().expect("a parsed model validates");
            let fitted = model
                .to_fitted()
                .expect("a parsed model gives its expansion");
            assert!((1..=4).contains(&fitted.coefficients.len()));
            for row in &fitted.coefficients {
                assert_eq!(row.len(), basis.len());
                assert!(row.iter().all(|c| c.is_finite()));
            }
        }
        Err(e) => assert!(!e.to_string().contains('\n')),
    }
});
