//! Time-series statistics: windowed means with a block-averaging standard error
//! (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989)), the dominant period of a signal, and
//! the end of an initial transient (MSER-5, White, Simulation 69, 323 (1997)).

/// Arithmetic mean (0 for an empty slice).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// A mean with its standard error from block averaging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockEstimate {
    /// Mean of the samples used.
    pub mean: f64,
    /// Standard error of the mean.
    pub stderr: f64,
    /// Samples per block at the chosen block size.
    pub block_len: usize,
    /// Number of blocks at the chosen block size.
    pub blocks: usize,
}

fn block_stderr(x: &[f64], b: usize) -> (f64, usize) {
    let nb = x.len() / b;
    // Use the last nb·b samples (the latest, most settled part of the window).
    let start = x.len() - nb * b;
    let means: Vec<f64> = (0..nb).map(|i| mean(&x[start + i * b..start + (i + 1) * b])).collect();
    let m = mean(&means);
    let var = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (nb as f64 - 1.0);
    ((var / nb as f64).sqrt(), nb)
}

/// Mean of `x` with a standard error that accounts for autocorrelation: blocks of
/// `min_block`, 2·`min_block`, 4·`min_block`, … samples while at least 16 blocks remain
/// (at least 4 if the series is short), and the largest standard error over those sizes (the
/// conservative end of the blocking plateau). None with fewer than 2·`min_block` samples.
pub fn block_average(x: &[f64], min_block: usize) -> Option<BlockEstimate> {
    let b0 = min_block.max(1);
    if x.len() < 2 * b0 {
        return None;
    }
    let m = mean(x);
    let min_blocks = if x.len() / b0 >= 16 { 16 } else { 2 };
    let mut best = BlockEstimate { mean: m, stderr: 0.0, block_len: b0, blocks: 0 };
    let mut b = b0;
    while x.len() / b >= min_blocks {
        let (se, nb) = block_stderr(x, b);
        if se >= best.stderr || best.blocks == 0 {
            best = BlockEstimate { mean: m, stderr: se, block_len: b, blocks: nb };
        }
        b *= 2;
    }
    Some(best)
}

/// Fewest whole periods a periodic signal needs for a standard error.
pub const MIN_PERIODS: usize = 4;

/// Mean of a periodic `x` over its last k = ⌊n / `samples_per_period`⌋ whole periods, with the
/// standard error from the k per-period means (each period one sample: the oscillation
/// itself averages out inside a period, so what is left between periods is the noise and any
/// misfit of the period). None with fewer than [`MIN_PERIODS`] periods: two or three
/// nearly equal means say nothing about their scatter, and block averaging with blocks
/// shorter than a period mistakes the oscillation for noise.
///
/// The error is scaled by the Student-t quantile for one standard deviation at k − 1
/// degrees of freedom, approximated by 1 + 0.6/(k − 1) (1.20 at 3, 1.11 at 5, 1.06 at 10;
/// exact values 1.20, 1.11, 1.05), since k is small.
///
/// The second value is the drift over the window: |b|·W/√12, with b the least-squares slope
/// of the per-period means (per sample) and W the window's length in samples. It is taken
/// from the period means rather than from the samples, because a lopsided oscillation (a
/// sawtooth) has a nonzero slope over whole periods without any drift.
pub fn period_average(x: &[f64], samples_per_period: f64) -> Option<(BlockEstimate, f64)> {
    if samples_per_period.is_nan() || samples_per_period < 1.0 {
        return None;
    }
    let k = (x.len() as f64 / samples_per_period).floor() as usize;
    if k < MIN_PERIODS {
        return None;
    }
    // The last k periods, aligned to the end of the series (the most settled part).
    let end = x.len() as f64;
    let bound = |i: usize| (end - (k - i) as f64 * samples_per_period).round().max(0.0) as usize;
    let from = whole_periods_start(x.len(), samples_per_period);
    let period_mean = |i: usize| mean(&x[bound(i)..bound(i + 1).min(x.len())]);
    // Two passes (no cancellation when the periods agree to 1e-8 of the mean).
    let mp = (0..k).map(period_mean).sum::<f64>() / k as f64;
    let var = (0..k).map(|i| (period_mean(i) - mp).powi(2)).sum::<f64>() / (k as f64 - 1.0);
    let t = 1.0 + 0.6 / (k as f64 - 1.0);
    // Slope of the period means against the period index, centred: Σ(i − c)(m_i − m̄)/Σ(i − c)².
    let c = (k as f64 - 1.0) / 2.0;
    let sxx = (0..k).map(|i| (i as f64 - c).powi(2)).sum::<f64>();
    let sxy = (0..k).map(|i| (i as f64 - c) * (period_mean(i) - mp)).sum::<f64>();
    let drift = (sxy / sxx).abs() / samples_per_period * (x.len() - from) as f64 / 12f64.sqrt();
    let est = BlockEstimate {
        mean: mean(&x[from..]),
        stderr: t * (var / k as f64).sqrt(),
        block_len: samples_per_period.round() as usize,
        blocks: k,
    };
    Some((est, drift))
}

/// Index where the last ⌊n / `samples_per_period`⌋ whole periods of a series of n samples
/// begin (0 when not even one period fits): the window [`period_average`] averages.
pub fn whole_periods_start(n: usize, samples_per_period: f64) -> usize {
    if samples_per_period.is_nan() || samples_per_period < 1.0 {
        return 0;
    }
    let k = (n as f64 / samples_per_period).floor();
    (n as f64 - k * samples_per_period).round().max(0.0) as usize
}

/// The dominant period of `x` (sampled every `dt`), when the periodogram has a clear peak: at
/// least two periods in the series, a peak power above 20× the median power, and fluctuations
/// above 1e-9 of the mean (not round-off). The series is
/// decimated to at most 2048 samples first (the DFT here is O(n²)).
pub fn dominant_period(x: &[f64], dt: f64) -> Option<f64> {
    let stride = x.len().div_ceil(2048).max(1);
    let y: Vec<f64> = x.chunks(stride).map(mean).collect();
    let n = y.len();
    if n < 16 {
        return None;
    }
    let m = mean(&y);
    // A signal flat to round-off (pure Couette) has no period, only bit noise.
    let sd = (y.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n as f64).sqrt();
    if sd <= 1e-9 * m.abs() {
        return None;
    }
    let power: Vec<f64> = (1..=n / 2)
        .map(|k| {
            let (mut re, mut im) = (0.0, 0.0);
            for (i, v) in y.iter().enumerate() {
                let ph = 2.0 * std::f64::consts::PI * (k * i) as f64 / n as f64;
                re += (v - m) * ph.cos();
                im -= (v - m) * ph.sin();
            }
            re * re + im * im
        })
        .collect();
    let (kmax, pmax) = power.iter().enumerate().fold((0, 0.0), |a, (i, &p)| if p > a.1 { (i, p) } else { a });
    let mut sorted = power.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let median = sorted[sorted.len() / 2];
    let k = kmax + 1;
    if k < 2 || pmax <= 20.0 * median || pmax == 0.0 {
        return None;
    }
    // Parabolic refinement of the peak frequency.
    let (pl, pr) = (if kmax > 0 { power[kmax - 1] } else { pmax }, power.get(kmax + 1).copied().unwrap_or(pmax));
    let denom = pl - 2.0 * pmax + pr;
    let shift = if denom.abs() > 0.0 { 0.5 * (pl - pr) / denom } else { 0.0 };
    Some(n as f64 * stride as f64 * dt / (k as f64 + shift.clamp(-0.5, 0.5)))
}

/// MSER-5 truncation point: batch means of 5 samples, and the number of leading samples d
/// (a multiple of 5, at most half the series) minimising Σ_{i>d} (y_i − ȳ_d)² / (n − d)².
pub fn mser_truncation(x: &[f64]) -> usize {
    let y: Vec<f64> = x.chunks_exact(5).map(mean).collect();
    let nb = y.len();
    if nb < 4 {
        return 0;
    }
    let mut best = (f64::INFINITY, 0);
    for d in 0..=nb / 2 {
        let tail = &y[d..];
        let m = mean(tail);
        let ss = tail.iter().map(|v| (v - m).powi(2)).sum::<f64>();
        let score = ss / ((nb - d) as f64).powi(2);
        if score < best.0 {
            best = (score, d);
        }
    }
    best.1 * 5
}

/// Least-squares slope of y against x.
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let (mx, my) = (mean(x), mean(y));
    let sxx = x.iter().map(|v| (v - mx).powi(2)).sum::<f64>();
    if sxx == 0.0 {
        return 0.0;
    }
    x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum::<f64>() / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    /// AR(1) noise x_i = a x_{i−1} + e_i with a deterministic generator.
    fn ar1(n: usize, a: f64, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut rnd = || {
            // Sum of 12 uniforms − 6 ≈ N(0, 1).
            (0..12)
                .map(|_| {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    (s >> 11) as f64 / (1u64 << 53) as f64
                })
                .sum::<f64>()
                - 6.0
        };
        let mut x = vec![0.0; n];
        for i in 1..n {
            x[i] = a * x[i - 1] + rnd();
        }
        x
    }

    #[test]
    fn block_averaging_recovers_the_error_of_correlated_noise() {
        // For AR(1) with unit innovations: var = 1/(1 − a²), integrated autocorrelation
        // τ = (1 + a)/(1 − a), so stderr ≈ √(var·τ/n). a = 0.9, n = 2¹⁶: √(5.26·19/65536) = 0.039.
        let (a, n) = (0.9, 1 << 16);
        let x = ar1(n, a, 12345);
        let expect = ((1.0 / (1.0 - a * a)) * (1.0 + a) / (1.0 - a) / n as f64).sqrt();
        let est = block_average(&x, 1).unwrap();
        // Blocking estimates scatter by ~1/√(2·blocks) ≈ 18 % at 16 blocks; the max over sizes
        // leans high. Naive (uncorrelated) stderr would be 4.4× too small.
        assert!(est.stderr > 0.8 * expect && est.stderr < 1.6 * expect, "{:e} vs {expect:e}", est.stderr);
        let naive = (x.iter().map(|v| v * v).sum::<f64>() / n as f64 / n as f64).sqrt();
        assert!(est.stderr > 2.5 * naive);
    }

    #[test]
    fn dominant_period_of_a_noisy_sine() {
        let dt = 0.1;
        let noise = ar1(3000, 0.0, 7);
        let x: Vec<f64> =
            (0..3000).map(|i| (2.0 * std::f64::consts::PI * i as f64 * dt / 12.5).sin() + 0.2 * noise[i]).collect();
        let p = dominant_period(&x, dt).unwrap();
        // 24 periods in the record: frequency resolution 1/300, refined by the parabola.
        assert!((p - 12.5).abs() < 0.2, "period {p}");
        assert!(dominant_period(&noise, dt).is_none(), "white noise has no dominant period");
    }

    /// A lopsided oscillation like η(t) of a tumbling vesicle (a sharp peak once per
    /// half-turn), period `p` samples, around mean `mu` (the harmonics average to zero over a
    /// period), plus AR(1) noise of amplitude `noise`.
    fn tumbling_like(n: usize, p: f64, mu: f64, noise: f64, seed: u64) -> Vec<f64> {
        let e = ar1(n, 0.8, seed);
        (0..n)
            .map(|i| {
                let ph = 2.0 * std::f64::consts::PI * i as f64 / p;
                mu + 0.25 * ph.sin() + 0.12 * (2.0 * ph).sin() + 0.06 * (3.0 * ph).cos() + noise * e[i]
            })
            .collect()
    }

    #[test]
    fn period_average_needs_four_periods_and_its_error_covers_the_true_mean() {
        let p = 180.0;
        assert!(period_average(&tumbling_like(719, p, 1.9, 0.01, 1), p).is_none(), "3.99 periods");
        let (e, _) = period_average(&tumbling_like(720, p, 1.9, 0.01, 1), p).unwrap();
        assert_eq!(e.blocks, 4);
        // Coverage over 200 noise realisations and window ends between 4 and 6 periods, with
        // the period known to 1 % (as from the drift of θ): the stated error must cover the
        // true mean as a 1σ error would: 68 % within 1σ, and within 2σ the t distribution's
        // P(|T| < 2·t₁) ≈ 90–92 % at 3–5 degrees of freedom (not 95 %: the t factor is the
        // one for 1σ). Allowed: at least 55 % and 85 %, about 4 binomial standard deviations
        // (±3.3 % and ±2 % at 200 draws) below. The old estimate (block averaging over two
        // blocks of two periods, or one-sample blocks) covers 12 % within 1σ here.
        let (mut in1, mut in2, mut errs) = (0, 0, Vec::new());
        for seed in 0..200u64 {
            let n = 730 + (seed as usize * 7) % 360;
            let x = tumbling_like(n, p, 1.9, 0.01, seed + 10);
            let (e, drift) = period_average(&x, p * 1.01).unwrap();
            let se = e.stderr.hypot(drift);
            let dev = (e.mean - 1.9).abs();
            in1 += (dev <= se) as u32;
            in2 += (dev <= 2.0 * se) as u32;
            errs.push(se);
        }
        assert!(in1 >= 110 && in2 >= 170, "coverage 1σ {in1}/200, 2σ {in2}/200");
        // The error is stable from one window end to the next (the old two-block estimate
        // jumped 30× between neighbouring samples): the spread of the stated errors over
        // the realisations stays within a factor of 10 between its 5th and 95th percentiles.
        errs.sort_by(|a, b| a.total_cmp(b));
        let (lo, hi) = (errs[10], errs[190]);
        assert!(hi < 10.0 * lo, "stated errors from {lo:e} to {hi:e}");
    }

    #[test]
    fn period_average_sees_a_drift_that_the_period_means_share() {
        // A mean creeping up by 0.02 over the window: the drift term must be about
        // 0.02/√12 ≈ 0.0058 (a linear ramp of total rise R has spread R/√12).
        let p = 100.0;
        let n = 1000;
        let x: Vec<f64> =
            tumbling_like(n, p, 1.0, 0.0, 3).iter().enumerate().map(|(i, v)| v + 0.02 * i as f64 / n as f64).collect();
        let (_, drift) = period_average(&x, p).unwrap();
        assert!((drift - 0.02 / 12f64.sqrt()).abs() < 0.1 * 0.02 / 12f64.sqrt(), "drift {drift}");
        // And a lopsided oscillation without drift has none (the slope of the samples over
        // whole periods would not be zero for this shape).
        let (_, none) = period_average(&tumbling_like(n, p, 1.0, 0.0, 3), p).unwrap();
        assert!(none < 1e-12, "drift {none}");
    }

    #[test]
    fn mser_finds_the_end_of_a_decaying_transient() {
        let noise = ar1(2000, 0.0, 99);
        let x: Vec<f64> = (0..2000).map(|i| 5.0 * (-(i as f64) / 100.0).exp() + 0.01 * noise[i]).collect();
        let d = mser_truncation(&x);
        // The transient is below the noise (0.01·1) after ~100·ln(500) ≈ 620 samples.
        assert!(d > 300 && d < 1000, "truncation {d}");
    }
}
