//! The coupled fluid–membrane time step (DESIGN.md §3), for any number of vesicles:
//!
//! 1. membrane forces from the node positions X (`membrane::forces`, exact gradient), plus the
//!    repulsion between vesicles and from the walls (`membrane::repulsion`);
//! 2. spread them to the lattice (`ibm::spread`);
//! 3. collide and stream, measuring the wall stress (`fluid::Fluid::step`);
//! 4. interpolate the half-force velocity u = (Σ f c + F/2)/ρ to the nodes (`ibm::interpolate`)
//!    and move them, X ← X + u (unwrapped x);
//! 5. refill the inside/outside flags (`flags`), which set τ_in for the next step.
//!
//! The velocity of step 4 is that of the streamed populations with the force of this step,
//! u^{n+1} = (Σ f^{n+1} c + F^n/2)/ρ (Krüger's order, numerics.md §2.4). Handing over the
//! pre-collision velocity of the fused kernel instead (which sees F^n only by half) delays the
//! membrane's response by a step and made the linear2 and peskin3 kernels blow up at κ = 0.01
//! where this order is stable at κ = 0.3 (measured; docs/stability.md). Nothing here allocates.
use crate::boundary::Boundary;
use crate::flags::FlagFiller;
use crate::fluid::{Fluid, FluidConfig, FluidError, WallStress};
use crate::ibm::interpolate::{interpolate, interpolate_kept};
use crate::ibm::spread::{spread, spread_keep};
use crate::ibm::{DeltaKernel, Stencil};
use crate::membrane::repulsion::{self, Domain, Repulsion};
use crate::membrane::{Mechanics, Membrane};
use crate::precision::Real;
use serde::{Deserialize, Serialize};

/// The initial fluid state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FluidInit {
    /// The linear Couette profile with its non-equilibrium part (a channel), or rest.
    #[default]
    Shear,
    /// At rest (the study's start).
    Rest,
}

/// Everything that defines a suspension in lattice units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuspensionConfig {
    /// The fluid (τ_in is the inside relaxation time).
    pub fluid: FluidConfig,
    /// The immersed-boundary kernel.
    pub kernel: DeltaKernel,
    /// Membrane moduli.
    pub mechanics: Mechanics,
    /// Repulsion between vesicles and from walls.
    pub repulsion: Repulsion,
}

/// Fluid plus vesicles.
pub struct Suspension<T: Real> {
    fluid: Fluid<T>,
    membranes: Vec<Membrane>,
    cfg: SuspensionConfig,
    filler: FlagFiller,
    /// Each node's IBM stencil, kept from spreading for the interpolation (all membranes'
    /// nodes one after the other).
    stencils: Vec<(Stencil, Stencil)>,
}

impl<T: Real> Suspension<T> {
    /// Builds the fluid, flags the insides and initialises the fluid.
    pub fn new(cfg: SuspensionConfig, mut membranes: Vec<Membrane>, init: FluidInit) -> Result<Self, FluidError> {
        for m in membranes.iter_mut() {
            m.ensure_scratch();
        }
        let max_nodes = membranes.iter().map(|m| m.len()).max().unwrap_or(0);
        let mut s = Suspension {
            fluid: Fluid::new(cfg.fluid)?,
            membranes,
            cfg,
            filler: FlagFiller::new(max_nodes),
            stencils: Vec::new(),
        };
        s.size_stencils();
        s.refill_flags();
        match init {
            FluidInit::Shear => s.fluid.init_shear(),
            FluidInit::Rest => s.fluid.init_rest(),
        }
        Ok(s)
    }

    fn size_stencils(&mut self) {
        let n = self.membranes.iter().map(|m| m.len()).sum();
        self.stencils.resize(n, (Stencil::EMPTY, Stencil::EMPTY));
    }

    /// Whether the viscosity contrast needs flags at all (Λ ≠ 1).
    fn contrast(&self) -> bool {
        self.cfg.fluid.tau_in != self.cfg.fluid.tau_out && !self.membranes.is_empty()
    }

    fn refill_flags(&mut self) {
        if self.contrast() {
            let grid = self.fluid.grid();
            let any = self.filler.refill(&self.membranes, &grid, self.fluid.inside_mut());
            self.fluid.set_inside_rows(if any { self.filler.rows() } else { None }, self.filler.columns());
        }
    }

    /// The repulsion domain: periodic length and wall planes.
    pub fn domain(&self) -> Domain {
        let g = self.fluid.grid();
        let walls = match self.cfg.fluid.boundary {
            Boundary::PeriodicBox => None,
            Boundary::Channel { .. } => Some((-0.5, g.ny as f64 - 0.5)),
        };
        Domain { lx: g.nx as f64, walls }
    }

    /// One coupled time step; returns the wall stress.
    pub fn step(&mut self) -> WallStress {
        self.advance(false)
    }

    /// The same step by the reference paths: the all-pairs repulsion
    /// (`repulsion::apply_reference`), and stencils computed afresh for spreading and again
    /// for interpolating (`ibm::spread::spread`, `ibm::interpolate::interpolate`). `step`
    /// must agree with it to the bit (`tests::the_coupled_step_equals_its_reference_path_bit_for_bit`).
    pub fn step_reference(&mut self) -> WallStress {
        self.advance(true)
    }

    fn advance(&mut self, reference: bool) -> WallStress {
        let grid = self.fluid.grid();
        let boundary = self.cfg.fluid.boundary;
        let kernel = self.cfg.kernel;
        if !self.membranes.is_empty() {
            // 1. forces
            for m in self.membranes.iter_mut() {
                m.internal_forces(&self.cfg.mechanics);
            }
            let dom = self.domain();
            if reference {
                repulsion::apply_reference(&mut self.membranes, &self.cfg.repulsion, &dom);
            } else {
                repulsion::apply(&mut self.membranes, &self.cfg.repulsion, &dom);
            }
            // 2. spread, keeping the stencils for step 4 (the nodes do not move in between)
            let field = self.fluid.force_mut();
            field.clear();
            let mut kept = &mut self.stencils[..];
            for m in &self.membranes {
                let (mine, rest) = kept.split_at_mut(m.len());
                if reference {
                    spread(m, kernel, &grid, &boundary, field);
                } else {
                    spread_keep(m, kernel, &grid, &boundary, field, mine);
                }
                kept = rest;
            }
        }
        // 3. collide and stream; the fast path computes the post-stream velocity where the
        // stencils reach (the blocks the spreading wrote), inside the sweep where it can
        let stress =
            if reference || self.membranes.is_empty() { self.fluid.step() } else { self.fluid.step_prefilled() };
        if !self.membranes.is_empty() {
            // 4. interpolate the post-stream velocity and move
            let fluid = &mut self.fluid;
            let mut kept = &self.stencils[..];
            for m in self.membranes.iter_mut() {
                let (mine, rest) = kept.split_at(m.len());
                kept = rest;
                if reference {
                    interpolate(m, kernel, &grid, &boundary, |x, y| fluid.velocity_memo(x, y));
                } else {
                    interpolate_kept(m, mine, fluid);
                }
                for (p, v) in m.pos.iter_mut().zip(&m.vel) {
                    p[0] += v[0];
                    p[1] += v[1];
                }
            }
            // 5. flags for the next step
            self.refill_flags();
        }
        stress
    }

    /// The fluid.
    pub fn fluid(&self) -> &Fluid<T> {
        &self.fluid
    }

    /// The fluid, mutably (checkpoint restore).
    pub fn fluid_mut(&mut self) -> &mut Fluid<T> {
        &mut self.fluid
    }

    /// The membranes.
    pub fn membranes(&self) -> &[Membrane] {
        &self.membranes
    }

    /// Replaces the membranes (checkpoint restore) and refills the flags.
    pub fn set_membranes(&mut self, membranes: Vec<Membrane>) {
        self.membranes = membranes;
        for m in self.membranes.iter_mut() {
            m.ensure_scratch();
        }
        self.size_stencils();
        self.refill_flags();
    }

    /// The configuration.
    pub fn config(&self) -> &SuspensionConfig {
        &self.cfg
    }

    /// Total membrane energy (internal energies plus repulsion).
    pub fn membrane_energy(&self) -> f64 {
        let internal: f64 = self.membranes.iter().map(|m| m.energy(&self.cfg.mechanics)).sum();
        internal + repulsion::energy(&self.membranes, &self.cfg.repulsion, &self.domain())
    }
}
