//! The one seedable pseudo-random generator of sfr (SplitMix64, Steele, Lea and Flood, "Fast splittable
//! pseudorandom number generators", OOPSLA 2014): EM's deterministic initialization, lobe sampling with a
//! seed, and every test's random directions; no `rand` dependency.

/// SplitMix64: 64 bits of state, period 2^64, passes BigCrush; the same seed always gives the same stream.
///
/// ```
/// use sfr_core::rng::SplitMix64;
/// let mut rng = SplitMix64::new(7);
/// let d = rng.unit_vector();
/// assert!(((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - 1.0).abs() < 1e-15);
/// assert_eq!(SplitMix64::new(7).unit_vector(), d);
/// ```
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator started at `seed`.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform variate in `[0, 1)` with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniformly distributed unit vector (Archimedes: `z` uniform in `[-1, 1]`, azimuth uniform).
    pub fn unit_vector(&mut self) -> [f64; 3] {
        let z = 2.0 * self.uniform() - 1.0;
        self.at_height(z)
    }

    /// A uniformly distributed unit vector of the upper hemisphere `z >= 0`.
    pub fn upper_unit_vector(&mut self) -> [f64; 3] {
        let z = self.uniform();
        self.at_height(z)
    }

    /// A unit vector of height `z` and uniform azimuth.
    fn at_height(&mut self, z: f64) -> [f64; 3] {
        let phi = 2.0 * core::f64::consts::PI * self.uniform();
        let r = (1.0 - z * z).max(0.0).sqrt();
        [r * phi.cos(), r * phi.sin(), z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_uniform() {
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        let mut sum = 0.0;
        for _ in 0..10_000 {
            let u = a.uniform();
            assert_eq!(u, b.uniform());
            assert!((0.0..1.0).contains(&u));
            sum += u;
        }
        assert!((sum / 10_000.0 - 0.5).abs() < 0.01);
        // the published first output of SplitMix64 seeded with 0
        assert_eq!(SplitMix64::new(0).next_u64(), 0xE220_A839_7B1D_CDAF);
    }
}
