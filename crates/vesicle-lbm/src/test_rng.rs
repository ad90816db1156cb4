//! A small deterministic generator (xorshift64) for the unit tests: reproducible random
//! inputs without a crate.

/// xorshift64 (Marsaglia), uniform in [0, 1) from the top 53 bits.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}
