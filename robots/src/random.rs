//! Seeded randomness that gives the same numbers on every platform and crate version: ChaCha8
//! streams, with floats made from their top 53 bits (not through a distribution crate).

use rand_chacha::rand_core::Rng;
pub use rand_chacha::rand_core::SeedableRng;
pub use rand_chacha::ChaCha8Rng;

/// A seed for a child stream (one per parallel worker, drawn in the workers' order).
pub fn child_seed(rng: &mut ChaCha8Rng) -> u64 {
    rng.next_u64()
}

/// A uniform draw in [0, 1).
pub fn unit_interval(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform draw in [low, high).
pub fn uniform(rng: &mut ChaCha8Rng, low: f64, high: f64) -> f64 {
    low + (high - low) * unit_interval(rng)
}

/// A uniform integer in 0..n (n >= 1), by rejection so that every value is equally likely.
pub fn index(rng: &mut ChaCha8Rng, n: usize) -> usize {
    assert!(n >= 1);
    let n = n as u64;
    let zone = u64::MAX - u64::MAX % n;
    loop {
        let v = rng.next_u64();
        if v < zone {
            return (v % n) as usize;
        }
    }
}

/// A standard normal draw (Box-Muller from two uniforms, so platform-independent).
pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2) = (uniform(rng, f64::EPSILON, 1.0), unit_interval(rng));
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}
