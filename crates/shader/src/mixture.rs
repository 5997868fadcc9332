//! Lobe mixtures as shader code (evaluation and sampling).

/// Placeholder.
#[derive(Clone, Copy, Debug)]
pub struct MixtureShader;
