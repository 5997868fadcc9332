//! sfr-em: Expectation-Maximization for lobe mixtures (being written).
