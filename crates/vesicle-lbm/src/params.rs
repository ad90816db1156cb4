//! Parameters: the dimensionless inputs of DESIGN.md §2 and the ONE place where they become
//! lattice values (`Params::derive`). Quantities in lattice units carry the `lat_` prefix in
//! Rust; their JSON names are those of the contract (`shear_rate`, `u_wall`, …).
//!
//! R0 is the perimeter radius P/(2π); ρ0 = 1. With the defaults (R0 = 20, χ = 0.2, Re = 0.5,
//! τ_out = 1) this reproduces the study: Ly = 200, γ = 2.083e-4, 10⁶ steps.
use crate::collision::CollisionKind;
use crate::ibm::DeltaKernel;
use crate::suspension::FluidInit;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Largest lattice accepted by the core (nodes). The service may set a lower limit.
pub const MAX_CELLS: usize = 4_000_000;
/// Largest number of time steps accepted.
pub const MAX_STEPS: u64 = 200_000_000;
/// Above this Mach number u_wall/c_s a run is rejected (compressibility error ~ Ma²).
pub const MACH_REJECT: f64 = 0.3;
/// Above this Mach number a run carries a warning.
pub const MACH_WARN: f64 = 0.1;

/// τ_in below which a run with vesicles carries a warning (docs/stability.md: at τ_in = 0.501
/// most linear2 cases blew up; at τ_in = 0.51 one of 75 linear2 cases did).
pub const TAU_IN_WARN: f64 = 0.51;

/// τ_out below which a run with vesicles carries a warning (docs/stability.md: at τ_out = 0.51
/// the local Mach number in the jets between vesicles reached 0.26 at φ = 15 %, 100× its median,
/// and all 29 unstable cases of the map ran there; at τ_out = 0.6 it stayed at the wall value).
pub const TAU_OUT_WARN: f64 = 0.6;

/// Largest bending modulus κ and spring constant κ_P that were stable for each kernel in the
/// measured map (docs/stability.md §1: stable in every row of that kernel).
pub fn stiffness_limits(kernel: DeltaKernel) -> (f64, f64) {
    match kernel {
        DeltaKernel::Peskin4 | DeltaKernel::Cosine4 => (3.0, 10.0),
        DeltaKernel::Peskin3 => (1.0, 3.0),
        DeltaKernel::Linear2 => (0.1, 1.0),
    }
}

/// Stop mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StopMode {
    /// Run the whole window [strain_skip, strain_end].
    #[default]
    Fixed,
    /// Stop once the mean is known to `tolerance` (DESIGN.md §4).
    Converged,
}

/// Collision operator name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Collision {
    /// Two-relaxation-time (default).
    #[default]
    Trt,
    /// BGK (as in the study).
    Bgk,
}

/// Storage precision of the populations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    /// Double precision.
    #[default]
    F64,
    /// Single precision, shifted populations.
    F32,
}

impl Precision {
    /// Name.
    pub fn name(&self) -> &'static str {
        match self {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        }
    }
}

/// The inputs of one simulation (DESIGN.md §2). Unknown keys are rejected; every key has a
/// default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Viscosity contrast Λ = η_in/η_out (default 1).
    pub lambda: f64,
    /// Number of vesicles N (default 1; exclusive with `phi`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub n_vesicles: Option<u32>,
    /// Area fraction φ, resolved to the nearest N (exclusive with `n_vesicles`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phi: Option<f64>,
    /// Capillary number Ca = η0 γ R0³/κ (default 10).
    pub ca: f64,
    /// Swelling degree (reduced area) Δ = 4πA/P² (default 0.8).
    pub swelling: f64,
    /// Reynolds number Re = ρ0 γ R0²/η0 (default 0.5).
    pub re: f64,
    /// Confinement χ = 2R0/Ly (default 0.2).
    pub confinement: f64,
    /// Resolution: R0 = P/(2π) in lattice units (default 20).
    pub r0: f64,
    /// Lx/Ly (default 1).
    pub aspect: f64,
    /// Relaxation time of the suspending fluid (default 1).
    pub tau_out: f64,
    /// Start of the averaging window, strain units γt (default 62.5 = 3·10⁵ steps at the study's γ).
    pub strain_skip: f64,
    /// End of the run, strain units (default 625/3 = 208.33 = 10⁶ steps at the study's γ).
    pub strain_end: f64,
    /// Local perimeter springs κ_P, lattice units (default 3).
    pub kappa_p: f64,
    /// Area penalty κ_A, lattice units (default 0.01).
    pub kappa_a: f64,
    /// Target membrane node spacing, lattice units (default 1).
    pub node_spacing: f64,
    /// `trt` or `bgk` (default trt).
    pub collision: Collision,
    /// TRT magic parameter (default 3/16).
    pub trt_magic: f64,
    /// `f64` or `f32` (default f64).
    pub precision: Precision,
    /// IBM kernel (default peskin4).
    pub kernel: DeltaKernel,
    /// `fixed` or `converged` (default fixed).
    pub stop: StopMode,
    /// Target relative standard error of η for `stop = converged` (default 0.01).
    pub tolerance: f64,
    /// Shortest averaging window for `stop = converged`, strain units (default 20).
    pub min_window: f64,
    /// Time-series sampling interval, strain units (default 0.1).
    pub sample_every: f64,
    /// Strains at which to keep a snapshot (default none; the final state is always kept).
    pub snapshots: Vec<f64>,
    /// Threads inside this job (default 1).
    pub threads: u32,
    /// Seed of the initial placement (default 1).
    pub seed: u64,
    /// Initial fluid: `shear` or `rest` (default shear).
    pub init: FluidInit,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            lambda: 1.0,
            n_vesicles: None,
            phi: None,
            ca: 10.0,
            swelling: 0.8,
            re: 0.5,
            confinement: 0.2,
            r0: 20.0,
            aspect: 1.0,
            tau_out: 1.0,
            strain_skip: 62.5,
            strain_end: 625.0 / 3.0,
            kappa_p: 3.0,
            kappa_a: 0.01,
            node_spacing: 1.0,
            collision: Collision::Trt,
            trt_magic: 0.1875,
            precision: Precision::F64,
            kernel: DeltaKernel::Peskin4,
            stop: StopMode::Fixed,
            tolerance: 0.01,
            min_window: 20.0,
            sample_every: 0.1,
            snapshots: Vec::new(),
            threads: 1,
            seed: 1,
            init: FluidInit::Shear,
        }
    }
}

/// All keys a parameter object may hold.
pub const KEYS: &[&str] = &[
    "lambda",
    "n_vesicles",
    "phi",
    "ca",
    "swelling",
    "re",
    "confinement",
    "r0",
    "aspect",
    "tau_out",
    "strain_skip",
    "strain_end",
    "kappa_p",
    "kappa_a",
    "node_spacing",
    "collision",
    "trt_magic",
    "precision",
    "kernel",
    "stop",
    "tolerance",
    "min_window",
    "sample_every",
    "snapshots",
    "threads",
    "seed",
    "init",
];

/// An input rejected before anything runs: the key at fault and why (with the limit).
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize, Deserialize)]
#[error("{field}: {message}")]
pub struct ParamError {
    /// The parameter key.
    pub field: String,
    /// What is wrong, with the limit.
    pub message: String,
}

impl ParamError {
    /// A new error.
    pub fn new(field: &str, message: impl Into<String>) -> Self {
        ParamError { field: field.to_string(), message: message.into() }
    }
}

/// Lattice values derived from `Params` (all lattice units, ρ0 = 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Derived {
    /// Columns (periodic direction), round(aspect·Ly).
    pub lx: usize,
    /// Fluid rows between the walls, round(2R0/χ); the channel width H = Ly.
    pub ly: usize,
    /// Realised confinement 2R0/Ly.
    pub chi: f64,
    /// Realised area fraction N A0/(Lx Ly).
    pub phi: f64,
    /// Number of vesicles.
    pub n_vesicles: usize,
    /// Relaxation time inside vesicles, ½ + Λ(τ_out − ½).
    pub tau_in: f64,
    /// Relaxation time outside.
    pub tau_out: f64,
    /// Kinematic viscosity outside, (τ_out − ½)/3.
    #[serde(rename = "nu_out")]
    pub lat_nu_out: f64,
    /// Dynamic viscosity of the suspending fluid η0 = ρ0 ν_out.
    #[serde(rename = "eta0")]
    pub lat_eta0: f64,
    /// Shear rate γ = Re ν_out/R0².
    #[serde(rename = "shear_rate")]
    pub lat_shear_rate: f64,
    /// Bending rigidity κ = η0 γ R0³/Ca.
    #[serde(rename = "kappa")]
    pub lat_kappa: f64,
    /// Perimeter springs κ_P.
    #[serde(rename = "kappa_p")]
    pub lat_kappa_p: f64,
    /// Area penalty κ_A.
    #[serde(rename = "kappa_a")]
    pub lat_kappa_a: f64,
    /// Top wall velocity u_wall = γ Ly.
    #[serde(rename = "u_wall")]
    pub lat_u_wall: f64,
    /// u_wall/c_s.
    pub mach: f64,
    /// R0 (lattice units).
    #[serde(rename = "r0")]
    pub lat_r0: f64,
    /// Rest area A0 = Δ π R0² of each vesicle's ellipse.
    #[serde(rename = "area0")]
    pub lat_area0: f64,
    /// Membrane nodes per vesicle, round(2πR0/node_spacing).
    pub nodes_per_vesicle: usize,
    /// Total steps, round(strain_end/γ).
    pub steps_total: u64,
    /// Steps before the averaging window, round(strain_skip/γ).
    pub steps_skip: u64,
    /// Steps between samples, max(1, round(sample_every/γ)).
    pub sample_every_steps: u64,
    /// Repulsion strength ε (node pairs and walls) = 10 η0 γ R0.
    #[serde(rename = "repulsion_strength")]
    pub lat_repulsion_strength: f64,
    /// Repulsion cut-off r_c (node pairs and walls).
    #[serde(rename = "repulsion_cutoff")]
    pub lat_repulsion_cutoff: f64,
}

impl Params {
    /// The number of vesicles asked for (explicit N, from φ, or the default 1); before
    /// validation, so it may be 0.
    fn requested_n(&self, lx: usize, ly: usize) -> usize {
        match (self.n_vesicles, self.phi) {
            (Some(n), _) => n as usize,
            (None, Some(phi)) => (phi * (lx * ly) as f64 / (self.swelling * PI * self.r0 * self.r0)).round() as usize,
            (None, None) => 1,
        }
    }

    /// Range checks of the raw inputs; every violated rule, each naming its key and limit.
    pub fn check(&self) -> Vec<ParamError> {
        let mut e = Vec::new();
        let finite = |k: &str, v: f64, e: &mut Vec<ParamError>| {
            let ok = v.is_finite();
            if !ok {
                e.push(ParamError::new(k, format!("must be a finite number, got {v}")));
            }
            ok
        };
        let positive = |k: &str, v: f64, e: &mut Vec<ParamError>| {
            if finite(k, v, e) && v <= 0.0 {
                e.push(ParamError::new(k, format!("must be > 0, got {v}")));
            }
        };
        positive("ca", self.ca, &mut e);
        positive("re", self.re, &mut e);
        positive("aspect", self.aspect, &mut e);
        positive("tolerance", self.tolerance, &mut e);
        positive("min_window", self.min_window, &mut e);
        positive("sample_every", self.sample_every, &mut e);
        positive("trt_magic", self.trt_magic, &mut e);
        let in_range = |k: &str, v: f64, lo: f64, hi: f64, lo_open: bool, e: &mut Vec<ParamError>| {
            if !v.is_finite() {
                e.push(ParamError::new(k, format!("must be a finite number, got {v}")));
            } else if (lo_open && v <= lo) || (!lo_open && v < lo) || v > hi {
                let l = if lo_open { "(" } else { "[" };
                e.push(ParamError::new(k, format!("must be in {l}{lo}, {hi}], got {v}")));
            }
        };
        in_range("lambda", self.lambda, 0.0, 1000.0, true, &mut e);
        in_range("swelling", self.swelling, 0.0, 1.0, true, &mut e);
        in_range("confinement", self.confinement, 0.0, 0.9, true, &mut e);
        in_range("r0", self.r0, 3.0, 500.0, false, &mut e);
        in_range("node_spacing", self.node_spacing, 0.25, 2.0, false, &mut e);
        in_range("kappa_p", self.kappa_p, 0.0, 1e3, false, &mut e);
        in_range("kappa_a", self.kappa_a, 0.0, 1e3, false, &mut e);
        in_range("strain_skip", self.strain_skip, 0.0, 1e7, false, &mut e);
        in_range("strain_end", self.strain_end, 0.0, 1e7, true, &mut e);
        if !(self.tau_out.is_finite() && self.tau_out > 0.5) {
            e.push(ParamError::new("tau_out", format!("must be > 0.5 (ν = (τ − ½)/3 > 0), got {}", self.tau_out)));
        } else if self.tau_out > 50.0 {
            e.push(ParamError::new("tau_out", format!("must be ≤ 50, got {}", self.tau_out)));
        }
        if self.strain_skip.is_finite() && self.strain_end.is_finite() && self.strain_skip >= self.strain_end {
            e.push(ParamError::new(
                "strain_skip",
                format!("must be < strain_end = {}, got {}", self.strain_end, self.strain_skip),
            ));
        }
        if self.n_vesicles.is_some() && self.phi.is_some() {
            e.push(ParamError::new("phi", "give either n_vesicles or phi, not both"));
        }
        if let Some(n) = self.n_vesicles {
            if n > 1000 {
                e.push(ParamError::new("n_vesicles", format!("must be ≤ 1000, got {n}")));
            }
        }
        if let Some(phi) = self.phi {
            in_range("phi", phi, 0.0, 0.9, true, &mut e);
        }
        if self.threads == 0 || self.threads > 64 {
            e.push(ParamError::new("threads", format!("must be in [1, 64], got {}", self.threads)));
        }
        for (i, s) in self.snapshots.iter().enumerate() {
            if !s.is_finite() || *s < 0.0 || (self.strain_end.is_finite() && *s > self.strain_end) {
                e.push(ParamError::new(
                    &format!("snapshots[{i}]"),
                    format!("must be a strain in [0, strain_end = {}], got {s}", self.strain_end),
                ));
            }
        }
        if self.snapshots.len() > 1000 {
            e.push(ParamError::new("snapshots", format!("at most 1000 snapshots, got {}", self.snapshots.len())));
        }
        e
    }

    /// The collision operator.
    pub fn collision_kind(&self) -> CollisionKind {
        match self.collision {
            Collision::Trt => CollisionKind::Trt { magic: self.trt_magic },
            Collision::Bgk => CollisionKind::Bgk,
        }
    }

    /// Validates and converts to lattice values. Placement (whether N vesicles fit) is checked
    /// by `crate::placement::place`.
    pub fn derive(&self) -> Result<Derived, Vec<ParamError>> {
        let errors = self.check();
        if !errors.is_empty() {
            return Err(errors);
        }
        let mut e = Vec::new();
        let ly = (2.0 * self.r0 / self.confinement).round() as usize;
        let lx = (self.aspect * ly as f64).round() as usize;
        if lx < 1 {
            e.push(ParamError::new("aspect", format!("gives Lx = round(aspect·Ly) = 0 (Ly = {ly})")));
        }
        let cells = lx.saturating_mul(ly);
        if cells > MAX_CELLS {
            e.push(ParamError::new(
                "r0",
                format!("the grid {lx}×{ly} = {cells} nodes exceeds the limit of {MAX_CELLS} (lower r0 or aspect, or raise confinement)"),
            ));
        }
        let nu_out = (self.tau_out - 0.5) / 3.0;
        let eta0 = nu_out; // ρ0 = 1
        let gamma = self.re * nu_out / (self.r0 * self.r0);
        let u_wall = gamma * ly as f64;
        let mach = u_wall * 3f64.sqrt();
        if mach > MACH_REJECT {
            e.push(ParamError::new(
                "re",
                format!(
                    "Mach number u_wall/c_s = {mach:.3} exceeds {MACH_REJECT} (u_wall = Re·ν_out·Ly/R0²); lower re or tau_out, or raise r0"
                ),
            ));
        }
        let steps = |strain: f64| (strain / gamma).round();
        let steps_total = steps(self.strain_end);
        if steps_total > MAX_STEPS as f64 {
            e.push(ParamError::new(
                "strain_end",
                format!("needs {steps_total:.3e} steps at γ = {gamma:.3e}, above the limit of {MAX_STEPS}"),
            ));
        }
        let n = self.requested_n(lx, ly);
        if self.phi.is_some() && n == 0 {
            e.push(ParamError::new("phi", format!("rounds to N = 0 vesicles in a {lx}×{ly} channel")));
        }
        let area0 = self.swelling * PI * self.r0 * self.r0;
        let kappa = eta0 * gamma * self.r0.powi(3) / self.ca;
        let (kappa_max, kappa_p_max) = stiffness_limits(self.kernel);
        if kappa > kappa_max {
            e.push(ParamError::new(
                "ca",
                format!(
                    "gives κ = η0γR0³/Ca = {kappa:.3}, above the stability limit {kappa_max} of kernel {} (docs/stability.md); raise ca",
                    self.kernel.name()
                ),
            ));
        }
        if self.kappa_p > kappa_p_max {
            e.push(ParamError::new(
                "kappa_p",
                format!(
                    "{} is above the stability limit {kappa_p_max} of kernel {} (docs/stability.md)",
                    self.kappa_p,
                    self.kernel.name()
                ),
            ));
        }
        if !e.is_empty() {
            return Err(e);
        }
        Ok(Derived {
            lx,
            ly,
            chi: 2.0 * self.r0 / ly as f64,
            phi: n as f64 * area0 / (lx * ly) as f64,
            n_vesicles: n,
            tau_in: 0.5 + self.lambda * (self.tau_out - 0.5),
            tau_out: self.tau_out,
            lat_nu_out: nu_out,
            lat_eta0: eta0,
            lat_shear_rate: gamma,
            lat_kappa: kappa,
            lat_kappa_p: self.kappa_p,
            lat_kappa_a: self.kappa_a,
            lat_u_wall: u_wall,
            mach,
            lat_r0: self.r0,
            lat_area0: area0,
            nodes_per_vesicle: ((2.0 * PI * self.r0 / self.node_spacing).round() as usize).max(8),
            steps_total: steps_total as u64,
            steps_skip: steps(self.strain_skip) as u64,
            sample_every_steps: (steps(self.sample_every) as u64).max(1),
            lat_repulsion_strength: 10.0 * eta0 * gamma * self.r0,
            lat_repulsion_cutoff: 2.0,
        })
    }

    /// Warnings for inputs that are allowed but doubtful (given the derived values).
    pub fn warnings(&self, d: &Derived) -> Vec<String> {
        let mut w = Vec::new();
        if d.mach > MACH_WARN {
            w.push(format!(
                "Mach number {:.3} > {MACH_WARN}: compressibility error ~Ma² = {:.1} %; raise r0 or lower tau_out",
                d.mach,
                100.0 * d.mach * d.mach
            ));
        }
        if self.collision == Collision::Bgk && d.tau_in > 2.0 && d.n_vesicles > 0 {
            w.push(format!(
                "BGK with tau_in = {:.2}: the interior viscosity is inaccurate at large τ (numerics.md §3.3); use collision = trt",
                d.tau_in
            ));
        }
        let (kappa_max, kappa_p_max) = stiffness_limits(self.kernel);
        if d.lat_kappa > kappa_max / 3.0 || self.kappa_p > kappa_p_max / 3.0 {
            w.push(format!(
                "κ = {:.3} or κ_P = {} is within a factor 3 of the stability limit of {} (κ ≤ {kappa_max}, κ_P ≤ {kappa_p_max})",
                d.lat_kappa,
                self.kappa_p,
                self.kernel.name()
            ));
        }
        if d.n_vesicles > 0 && self.tau_out < TAU_OUT_WARN {
            w.push(format!(
                "tau_out = {} < {TAU_OUT_WARN}: the outside fluid is nearly inviscid in lattice units; in the \
                 stability map at tau_out = 0.51 the local Mach number between vesicles reached 0.26 \
                 (the wall value was at most 0.03) and every unstable case ran there (docs/stability.md); \
                 raise tau_out (lower re or raise r0 to keep Mach small)",
                self.tau_out
            ));
        }
        if d.n_vesicles > 0 && d.tau_in < TAU_IN_WARN {
            // The stability map (docs/stability.md): at τ_in = 0.501 (Λ = 0.1, τ_out = 0.51)
            // most linear2 cases blew up; peskin4 held there, and at τ_in = 0.51 one linear2
            // case of 75 blew up (covered by the τ_out warning).
            let evidence = if self.kernel == DeltaKernel::Linear2 {
                "most linear2 cases at tau_in = 0.501 in the stability map blew up"
            } else {
                "the stability map has few cases there (docs/stability.md)"
            };
            w.push(format!(
                "tau_in = 0.5 + lambda·(tau_out − 0.5) = {:.4} < {TAU_IN_WARN}: the inside fluid is nearly inviscid \
                 in lattice units and the run may become unstable ({evidence}); raise tau_out or lambda",
                d.tau_in
            ));
        }
        if self.kernel == DeltaKernel::Cosine4 {
            w.push("kernel cosine4 violates the first-moment condition by ~2 %".into());
        }
        if self.swelling < 0.5 {
            w.push(format!(
                "swelling {} < 0.5: very elongated vesicles, poorly resolved near their tips",
                self.swelling
            ));
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_papers_parameters_derive_the_papers_lattice() {
        let d = Params::default().derive().unwrap();
        assert_eq!((d.lx, d.ly), (200, 200));
        // γ = 2.083e-4 (4 digits, the study's value), u_wall = γ Ly, Ma = 0.072.
        assert!((d.lat_shear_rate / 2.083e-4 - 1.0).abs() < 5e-4);
        assert!((d.lat_u_wall - d.lat_shear_rate * 200.0).abs() < 1e-15);
        assert!((d.mach - 0.0722).abs() < 5e-4);
        assert_eq!(d.steps_total, 1_000_000);
        assert_eq!(d.steps_skip, 300_000);
        assert_eq!(d.nodes_per_vesicle, 126);
        assert!((d.tau_in - 1.0).abs() < 1e-15);
        // φ = 2.5 / 7.5 / 15.1 / 22.6 % for N = 1 / 3 / 6 / 9 (one decimal, as the study quotes).
        for (n, phi) in [(1, 2.5), (3, 7.5), (6, 15.1), (9, 22.6)] {
            let p = Params { n_vesicles: Some(n), ..Params::default() };
            let d = p.derive().unwrap();
            assert!((100.0 * d.phi - phi).abs() < 0.05, "N = {n}: φ = {}", d.phi);
            // … and phi given as a number resolves back to the same N.
            let q = Params { phi: Some(phi / 100.0), ..Params::default() };
            assert_eq!(q.derive().unwrap().n_vesicles, n as usize);
        }
    }

    #[test]
    fn a_nearly_inviscid_inside_carries_the_stability_maps_warning() {
        // τ_in = ½ + Λ(τ_out − ½): Λ = 0.1 at τ_out = 0.51 gives 0.501, below TAU_IN_WARN.
        let at = |lambda: f64, kernel: DeltaKernel| {
            let p = Params { lambda, tau_out: 0.51, r0: 10.0, re: 0.05, kernel, kappa_p: 1.0, ..Params::default() };
            let d = p.derive().unwrap();
            p.warnings(&d).into_iter().filter(|w| w.contains("tau_in")).collect::<Vec<_>>()
        };
        let w = at(0.1, DeltaKernel::Linear2);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("0.5010") && w[0].contains("most linear2 cases"), "{}", w[0]);
        assert_eq!(at(0.1, DeltaKernel::Peskin4).len(), 1);
        // τ_in = 0.51 (Λ = 1): no τ_in warning (the τ_out warning covers that case).
        assert!(at(1.0, DeltaKernel::Linear2).is_empty());
    }

    #[test]
    fn a_nearly_inviscid_outside_carries_the_stability_maps_warning() {
        let at = |tau_out: f64, n_vesicles: Option<u32>| {
            let p = Params { tau_out, r0: 10.0, re: 0.05, n_vesicles, ..Params::default() };
            let d = p.derive().unwrap();
            p.warnings(&d).into_iter().filter(|w| w.contains("tau_out =")).count()
        };
        // The map: τ_out = 0.51 had local Mach spikes and all unstable cases; 0.6 had neither.
        assert_eq!(at(0.51, None), 1);
        assert_eq!(at(0.6, None), 0);
        // A fluid without vesicles has no jets between them.
        assert_eq!(at(0.51, Some(0)), 0);
    }

    #[test]
    fn mach_grows_as_one_over_r0_and_is_rejected_above_0_3() {
        let ma = |r0: f64| Params { r0, ..Params::default() }.derive().map(|d| d.mach);
        assert!((ma(10.0).unwrap() - 0.144).abs() < 1e-3);
        let err = ma(4.0).unwrap_err();
        assert_eq!(err[0].field, "re");
        assert!(err[0].message.contains("0.3"), "{}", err[0].message);
    }

    #[test]
    fn each_bad_input_names_its_key() {
        let cases: Vec<(Params, &str)> = vec![
            (Params { tau_out: 0.5, ..Params::default() }, "tau_out"),
            (Params { swelling: 1.2, ..Params::default() }, "swelling"),
            (Params { swelling: 0.0, ..Params::default() }, "swelling"),
            (Params { ca: -1.0, ..Params::default() }, "ca"),
            (Params { lambda: f64::NAN, ..Params::default() }, "lambda"),
            (Params { n_vesicles: Some(2), phi: Some(0.1), ..Params::default() }, "phi"),
            (Params { phi: Some(0.001), ..Params::default() }, "phi"),
            (Params { strain_skip: 300.0, ..Params::default() }, "strain_skip"),
            (Params { r0: 400.0, confinement: 0.05, ..Params::default() }, "r0"),
            (Params { threads: 0, ..Params::default() }, "threads"),
            (Params { snapshots: vec![-1.0], ..Params::default() }, "snapshots[0]"),
            (Params { kernel: DeltaKernel::Linear2, ..Params::default() }, "kappa_p"),
            (Params { ca: 0.05, ..Params::default() }, "ca"),
        ];
        for (p, key) in cases {
            let e = p.derive().unwrap_err();
            assert!(e.iter().any(|x| x.field == key), "{key}: got {e:?}");
        }
    }
}
