//! Dynamical regimes over the averaging window (DESIGN.md §4).
use serde::{Deserialize, Serialize};

/// Regime of one vesicle, or of the whole run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    /// No vesicles.
    None,
    /// Steady inclination with the membrane rotating.
    TankTreading,
    /// The whole vesicle rotates.
    Tumbling,
    /// Some vesicles tank-tread, the others tumble.
    Mixed,
    /// Neither criterion met (e.g. swinging, or a window too short).
    Undetermined,
}

/// Half-turn that makes a vesicle tumbling (degrees).
pub const TUMBLE_DROP_DEG: f64 = 180.0;
/// Largest standard deviation of θ of a tank-treading vesicle (degrees).
pub const TT_SD_DEG: f64 = 5.0;

/// Regime of one vesicle from its unwrapped angle over the window: `tumbling` if it decreases by
/// ≥ 180°, `tank_treading` if not and sd(θ) < 5°, else `undetermined`.
pub fn classify(theta_unwrapped: &[f64]) -> Regime {
    if theta_unwrapped.len() < 2 {
        return Regime::Undetermined;
    }
    let drop = theta_unwrapped[0] - theta_unwrapped[theta_unwrapped.len() - 1];
    if drop >= TUMBLE_DROP_DEG {
        return Regime::Tumbling;
    }
    let m = super::statistics::mean(theta_unwrapped);
    let sd = (theta_unwrapped.iter().map(|t| (t - m).powi(2)).sum::<f64>() / theta_unwrapped.len() as f64).sqrt();
    if sd < TT_SD_DEG {
        Regime::TankTreading
    } else {
        Regime::Undetermined
    }
}

/// Regime of the run from the vesicles' regimes.
pub fn combine(each: &[Regime]) -> Regime {
    if each.is_empty() {
        return Regime::None;
    }
    if each.iter().all(|r| *r == each[0]) {
        return each[0];
    }
    if each.iter().all(|r| matches!(r, Regime::TankTreading | Regime::Tumbling)) {
        Regime::Mixed
    } else {
        Regime::Undetermined
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thresholds_of_design_section_4() {
        let tt: Vec<f64> = (0..100).map(|i| 20.0 + 3.0 * (i as f64 * 0.3).sin()).collect();
        assert_eq!(classify(&tt), Regime::TankTreading);
        let tb: Vec<f64> = (0..100).map(|i| 45.0 - 2.0 * i as f64).collect();
        assert_eq!(classify(&tb), Regime::Tumbling);
        let swing: Vec<f64> = (0..100).map(|i| 10.0 * (i as f64 * 0.3).sin()).collect();
        assert_eq!(classify(&swing), Regime::Undetermined);
        use Regime::*;
        assert_eq!(combine(&[]), None);
        assert_eq!(combine(&[Tumbling, Tumbling]), Tumbling);
        assert_eq!(combine(&[Tumbling, TankTreading]), Mixed);
        assert_eq!(combine(&[Tumbling, Undetermined]), Undetermined);
    }
}
