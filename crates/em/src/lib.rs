//! sfr-em: Expectation-Maximization for lobe mixtures (being written): the parameter estimators and the
//! seeded generator are in place; see `docs/EM.md`.

pub mod estimators;
pub mod rng;
