//! Internal membrane forces as the exact gradient of a discrete energy (numerics.md §1.4 B):
//!
//! E_h = (κ/2) Σ_k θ_k²/l̄_k + Σ_j (κ_P/2)(l_j − l0_j)² + (κ_A/2)(A − A0)²
//!
//! F_k = −∂E_h/∂X_k = (M_k n̂_k − M_{k−1} n̂_{k−1}) + (S_k t̂_k − S_{k−1} t̂_{k−1}) − κ_A (A − A0) ∂A/∂X_k
//!
//! with, per segment j (X_j → X_{j+1}, unit tangent t̂_j, outward normal n̂_j = (t̂_y, −t̂_x)):
//! M_j = κ (c_{j+1} − c_j)/l_j, S_j = κ_P (l_j − l0_j) − κ (c_j² + c_{j+1}²)/4, node curvature
//! c_k = θ_k/l̄_k (θ_k the turning angle, l̄_k = (l_{k−1} + l_k)/2), ∂A/∂X_k = ½ R_cw(X_{k+1} − X_{k−1}).
//! It is the discrete analogue of the Kaoui et al. (PRE 77, 021903 (2008)) force density
//! f = [κ(c_ss + c³/2) − cζ] n + ζ_s t, conserves momentum and angular momentum to round-off,
//! and converges at O(ds²). F is the force the membrane exerts on the fluid.
use super::{angle, Mechanics, Membrane};
use crate::kernel::KernelPath;

/// Per-segment and per-node scratch of the force pass (allocated once per membrane).
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    len: Vec<f64>,
    tan: Vec<[f64; 2]>,
    curv: Vec<f64>,
    /// Segment resultants R_j.
    res: Vec<[f64; 2]>,
}

impl Scratch {
    pub(crate) fn new(n: usize) -> Self {
        Scratch { len: vec![0.0; n], tan: vec![[0.0; 2]; n], curv: vec![0.0; n], res: vec![[0.0; 2]; n] }
    }
    pub(crate) fn len(&self) -> usize {
        self.len.len()
    }
}

impl Membrane {
    /// Sets `force` to the internal forces −∇E_h (overwrites).
    pub fn internal_forces(&mut self, m: &Mechanics) {
        self.internal_forces_in(m, KernelPath::detect())
    }

    /// [`internal_forces`](Self::internal_forces) compiled for the instruction set of `path`
    /// (the portable build for `Portable` and `Reference`): the same operations, no fused
    /// ones, so the same bits in each. On the Zen 5 of the twenty-fourth session the AVX-512
    /// build's share of a coupled f64 step was 0.6 % of the samples, the AVX2 build's 1.0 %
    /// (perf). Panics if the CPU does not run `path`.
    fn internal_forces_in(&mut self, m: &Mechanics, path: KernelPath) {
        assert!(path.supported(), "{path:?} is not supported by this CPU");
        let n = self.pos.len();
        if n == 0 {
            return;
        }
        let area_term = -m.kappa_a * (super::shape::polygon_area(&self.pos) - self.area0);
        let s = &mut self.scratch;
        let work = ForcePass {
            m,
            area_term,
            pos: &self.pos[..n],
            rest: &self.rest_len[..n],
            force: &mut self.force[..n],
            len: &mut s.len[..n],
            tan: &mut s.tan[..n],
            curv: &mut s.curv[..n],
            res: &mut s.res[..n],
        };
        match path {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `path` is supported (asserted above).
            KernelPath::Avx512 => unsafe { work.run_avx512() },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            KernelPath::Avx2 => unsafe { work.run_avx2() },
            _ => work.run(),
        }
    }

    /// The discrete energy E_h whose negative gradient `internal_forces` computes.
    pub fn energy(&self, m: &Mechanics) -> f64 {
        let n = self.pos.len();
        let seg = |j: usize| {
            let (a, b) = (self.pos[j], self.pos[(j + 1) % n]);
            [b[0] - a[0], b[1] - a[1]]
        };
        let len = |e: [f64; 2]| (e[0] * e[0] + e[1] * e[1]).sqrt();
        let mut e_bend = 0.0;
        let mut e_spring = 0.0;
        for k in 0..n {
            let (ep, ek) = (seg((k + n - 1) % n), seg(k));
            let theta = angle::atan2(ep[0] * ek[1] - ep[1] * ek[0], ep[0] * ek[0] + ep[1] * ek[1]);
            let lbar = 0.5 * (len(ep) + len(ek));
            e_bend += theta * theta / lbar;
            e_spring += (len(ek) - self.rest_len[k]).powi(2);
        }
        let da = super::shape::polygon_area(&self.pos) - self.area0;
        0.5 * m.kappa * e_bend + 0.5 * m.kappa_p * e_spring + 0.5 * m.kappa_a * da * da
    }
}

/// Length and unit tangent of the segment a → b.
#[inline(always)]
fn segment(a: [f64; 2], b: [f64; 2]) -> (f64, [f64; 2]) {
    let e = [b[0] - a[0], b[1] - a[1]];
    let l = (e[0] * e[0] + e[1] * e[1]).sqrt();
    (l, [e[0] / l, e[1] / l])
}

/// R_j = M_j n̂_j + S_j t̂_j of segment j (length `l`, tangent `t`, rest length `l0`) between
/// node curvatures `cj` and `cn` (module docs).
#[inline(always)]
fn resultant(m: &Mechanics, l: f64, t: [f64; 2], l0: f64, cj: f64, cn: f64) -> [f64; 2] {
    let mm = m.kappa * (cn - cj) / l;
    let ss = m.kappa_p * (l - l0) - 0.25 * m.kappa * (cj * cj + cn * cn);
    // n̂ = (t_y, −t_x)
    [mm * t[1] + ss * t[0], -mm * t[0] + ss * t[1]]
}

/// F_k = R_k − R_{k−1} − κ_A (A − A0) ∂A/∂X_k at a node between neighbours `xm` and `xp`.
#[inline(always)]
fn node_force(before: [f64; 2], cur: [f64; 2], xm: [f64; 2], xp: [f64; 2], area_term: f64) -> [f64; 2] {
    // ∂A/∂X_k = ½ R_cw(X_{k+1} − X_{k−1}), R_cw(x, y) = (y, −x)
    let da = [0.5 * (xp[1] - xm[1]), -0.5 * (xp[0] - xm[0])];
    [cur[0] - before[0] + area_term * da[0], cur[1] - before[1] + area_term * da[1]]
}

/// One membrane's force pass: its nodes, rest lengths and the scratch it writes.
struct ForcePass<'a> {
    m: &'a Mechanics,
    area_term: f64,
    pos: &'a [[f64; 2]],
    rest: &'a [f64],
    force: &'a mut [[f64; 2]],
    len: &'a mut [f64],
    tan: &'a mut [[f64; 2]],
    curv: &'a mut [f64],
    res: &'a mut [[f64; 2]],
}

impl ForcePass<'_> {
    /// Segments, node curvatures c_k = θ_k/l̄_k (θ_k the turning angle from segment k − 1 to
    /// segment k, l̄_k their mean length), segment resultants, node forces. Each pass is a
    /// loop without the cyclic wrap, the wrapped element done apart, so that it runs several
    /// nodes at a time; `angle::atan2` has no branches. Node by node, with glibc's `atan2`,
    /// the pass took 3.0 µs per step for the 126 nodes at R0 = 20 (nineteenth session,
    /// docs/performance.md).
    #[inline(always)]
    fn run(self) {
        let ForcePass { m, area_term, pos, rest, force, len, tan, curv, res } = self;
        let n = pos.len();
        for j in 0..n - 1 {
            (len[j], tan[j]) = segment(pos[j], pos[j + 1]);
        }
        (len[n - 1], tan[n - 1]) = segment(pos[n - 1], pos[0]);
        curv[0] = curvature(tan[n - 1], tan[0], len[n - 1], len[0]);
        for k in 1..n {
            curv[k] = curvature(tan[k - 1], tan[k], len[k - 1], len[k]);
        }
        // Segment resultant R_j = M_j n̂_j + S_j t̂_j; F_k = R_k − R_{k−1} + area term.
        for j in 0..n - 1 {
            res[j] = resultant(m, len[j], tan[j], rest[j], curv[j], curv[j + 1]);
        }
        res[n - 1] = resultant(m, len[n - 1], tan[n - 1], rest[n - 1], curv[n - 1], curv[0]);
        force[0] = node_force(res[n - 1], res[0], pos[n - 1], pos[1 % n], area_term);
        for k in 1..n - 1 {
            force[k] = node_force(res[k - 1], res[k], pos[k - 1], pos[k + 1], area_term);
        }
        if n > 1 {
            force[n - 1] = node_force(res[n - 2], res[n - 1], pos[n - 2], pos[0], area_term);
        }
    }

    /// `run` compiled with AVX2: four nodes per vector instead of two. The same bits (no
    /// fused operations).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(self) {
        self.run()
    }

    /// `run` compiled with AVX-512: eight nodes per vector. The same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn run_avx512(self) {
        self.run()
    }
}

/// θ / l̄ at the node between a segment (tangent `tp`, length `lp`) and the next (`tk`, `lk`).
#[inline(always)]
fn curvature(tp: [f64; 2], tk: [f64; 2], lp: f64, lk: f64) -> f64 {
    let theta = angle::atan2(tp[0] * tk[1] - tp[1] * tk[0], tp[0] * tk[0] + tp[1] * tk[1]);
    theta / (0.5 * (lp + lk))
}

#[cfg(test)]
mod tests {
    use super::super::shape::ellipse_nodes;
    use super::*;
    use std::f64::consts::PI;

    fn wobbly(n: usize, seed: f64) -> Vec<[f64; 2]> {
        // r = 20(1 + 0.15 cos 2φ + 0.05 sin 3φ) at non-uniform angles (numerics.md §1.4 check).
        (0..n)
            .map(|k| {
                let p = 2.0 * PI * (k as f64 + 0.2 * ((k as f64 * 1.3 + seed).sin() + 1.0) * 0.5) / n as f64;
                let r = 20.0 * (1.0 + 0.15 * (2.0 * p).cos() + 0.05 * (3.0 * p).sin());
                [30.0 + r * p.cos(), 25.0 + r * p.sin()]
            })
            .collect()
    }

    /// A wobbly membrane of `n` nodes with its springs and area away from rest (rest lengths
    /// times `stretch`, rest area times `swell`), so that all three terms act, and mechanics
    /// for it.
    fn stressed(n: usize, seed: f64, stretch: f64, swell: f64) -> (Membrane, Mechanics) {
        let mut mem = Membrane::from_nodes(wobbly(n, seed));
        for l in mem.rest_len.iter_mut() {
            *l *= stretch;
        }
        mem.area0 *= swell;
        (mem, Mechanics { kappa: 0.7, kappa_p: 0.3, kappa_a: 0.05 })
    }

    #[test]
    fn internal_forces_are_minus_the_gradient_of_the_discrete_energy() {
        let (mut mem, mech) = stressed(100, 0.4, 0.98, 1.01);
        mem.internal_forces(&mech);
        let mut worst: f64 = 0.0;
        let fmax = mem.force.iter().map(|f| f[0].abs().max(f[1].abs())).fold(0.0, f64::max);
        let h = 1e-6;
        for k in 0..mem.len() {
            for d in 0..2 {
                let mut p = mem.clone();
                p.pos[k][d] += h;
                let mut q = mem.clone();
                q.pos[k][d] -= h;
                let grad = (p.energy(&mech) - q.energy(&mech)) / (2.0 * h);
                worst = worst.max((mem.force[k][d] + grad).abs());
            }
        }
        // Central differences with h = 1e-6 on E ~ 10: truncation O(h²) and cancellation
        // O(ε E/h) ~ 1e-9 of max|F| ~ 1 ([VN]: 1.2e-9); the issue asks for 1e-6.
        assert!(worst / fmax < 1e-6, "max |F + ∇E| / max|F| = {:e}", worst / fmax);
    }

    /// The AVX2 and AVX-512 builds of the force pass (whichever this CPU runs) give the
    /// portable build's forces to the bit: lane-wise operations without fused ones round
    /// alike at every width. A membrane of 101 nodes leaves a remainder for every vector width.
    #[test]
    fn vector_builds_of_the_force_pass_give_the_baseline_bits() {
        let (mut mem, mech) = stressed(101, 0.9, 1.03, 0.99);
        mem.internal_forces_in(&mech, KernelPath::Portable);
        let bits = |m: &Membrane| m.force.iter().map(|f| f.map(f64::to_bits)).collect::<Vec<_>>();
        let reference = bits(&mem);
        assert!(mem.force.iter().all(|f| f[0] != 0.0 && f[1] != 0.0), "every node should carry a force");
        let paths = [KernelPath::Avx2, KernelPath::Avx512, KernelPath::detect()];
        for path in paths.into_iter().filter(|p| p.supported()) {
            let mut m = mem.clone();
            m.force.iter_mut().for_each(|f| *f = [0.0; 2]);
            m.internal_forces_in(&mech, path);
            assert_eq!(bits(&m), reference, "{path:?}");
        }
    }

    #[test]
    fn internal_forces_have_zero_sum_and_zero_torque() {
        let mut mem = Membrane::from_nodes(wobbly(100, 1.1));
        for l in mem.rest_len.iter_mut() {
            *l *= 1.03;
        }
        mem.area0 *= 0.97;
        let mech = Mechanics { kappa: 0.7, kappa_p: 0.3, kappa_a: 0.05 };
        mem.internal_forces(&mech);
        let (mut fx, mut fy, mut tq, mut scale, mut tscale) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (p, f) in mem.pos.iter().zip(&mem.force) {
            fx += f[0];
            fy += f[1];
            tq += p[0] * f[1] - p[1] * f[0];
            scale += f[0].abs() + f[1].abs();
            tscale += (p[0] * f[1]).abs() + (p[1] * f[0]).abs();
        }
        // Telescoping sums of segment resultants: exact up to round-off of the summands.
        assert!(fx.abs() < 1e-12 * scale && fy.abs() < 1e-12 * scale, "sum F = ({fx:e}, {fy:e})");
        assert!(tq.abs() < 1e-12 * tscale, "torque {tq:e} (scale {tscale:e})");
    }

    #[test]
    fn circle_bending_force_is_radial_kappa_over_2r3_per_length() {
        let r = 20.0;
        let mut mem = Membrane::from_nodes(ellipse_nodes(r, 1.0, 1.0, [0.0, 0.0], 0.0));
        let mech = Mechanics { kappa: 1.0, kappa_p: 0.0, kappa_a: 0.0 };
        mem.internal_forces(&mech);
        let n = mem.len();
        let lbar = mem.perimeter() / n as f64;
        for (p, f) in mem.pos.iter().zip(&mem.force) {
            let radial = (f[0] * p[0] + f[1] * p[1]) / (p[0].hypot(p[1]));
            let expect = 0.5 / r.powi(3) * lbar;
            // Discrete curvature θ/l̄ vs 1/R differs at O((ds/R)²) ([VN]: 2e-4 at ds = 1).
            assert!((radial / expect - 1.0).abs() < 0.01, "radial {radial:e} vs {expect:e}");
        }
    }

    /// r(φ) = 20(1 + 0.15 cos 2φ + 0.05 sin 3φ) and its φ-derivatives of order 0…4 (analytic).
    fn r_derivs(p: f64) -> [f64; 5] {
        let (c2, s2, c3, s3) = ((2.0 * p).cos(), (2.0 * p).sin(), (3.0 * p).cos(), (3.0 * p).sin());
        [
            20.0 * (1.0 + 0.15 * c2 + 0.05 * s3),
            20.0 * (-0.3 * s2 + 0.15 * c3),
            20.0 * (-0.6 * c2 - 0.45 * s3),
            20.0 * (1.2 * s2 - 1.35 * c3),
            20.0 * (2.4 * c2 + 4.05 * s3),
        ]
    }

    /// Continuum bending density κ(c_ss + c³/2) n (κ = 1) of the wobbly shape at angle φ, from
    /// analytic derivatives of z(φ) = r(φ) e^{iφ} (numerics.md §1.4 reference, as in
    /// membrane_forces.py).
    fn continuum_bending(phi: f64) -> [f64; 2] {
        let r = r_derivs(phi);
        // z^(n) = Σ_k C(n,k) r^(k) i^(n−k) e^{iφ}; represent complex numbers as (re, im).
        let binom = [
            [1.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0, 0.0],
            [1.0, 2.0, 1.0, 0.0, 0.0],
            [1.0, 3.0, 3.0, 1.0, 0.0],
            [1.0, 4.0, 6.0, 4.0, 1.0],
        ];
        let ipow = |m: usize| [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]][m % 4];
        let mul = |a: [f64; 2], b: [f64; 2]| [a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]];
        let e = [phi.cos(), phi.sin()];
        let z = |n: usize| {
            let mut acc = [0.0, 0.0];
            for k in 0..=n {
                let t = mul(ipow(n - k), e);
                acc[0] += binom[n][k] * r[k] * t[0];
                acc[1] += binom[n][k] * r[k] * t[1];
            }
            acc
        };
        let (z1, z2, z3, z4) = (z(1), z(2), z(3), z(4));
        let cr = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
        let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
        let (u, u1, u2) = (cr(z1, z2), cr(z1, z3), cr(z2, z3) + cr(z1, z4));
        let (q, q1, q2) = (dot(z1, z1), 2.0 * dot(z1, z2), 2.0 * (dot(z2, z2) + dot(z1, z3)));
        let v = q.powf(1.5);
        let v1 = 1.5 * q.sqrt() * q1;
        let v2 = 0.75 / q.sqrt() * q1 * q1 + 1.5 * q.sqrt() * q2;
        let c = u / v;
        let c1 = (u1 * v - u * v1) / (v * v);
        let c2 = (u2 * v * v - u * v * v2 - 2.0 * u1 * v * v1 + 2.0 * u * v1 * v1) / (v * v * v);
        let (s1, s1p) = (q.sqrt(), 0.5 * q1 / q.sqrt());
        let css = (c2 / s1 - c1 * s1p / (s1 * s1)) / s1;
        let n = [z1[1] / s1, -z1[0] / s1];
        let f = css + 0.5 * c * c * c;
        [f * n[0], f * n[1]]
    }

    /// Nodes of the wobbly shape equally spaced in arclength.
    fn wobbly_arclength(n: usize) -> (Vec<[f64; 2]>, Vec<f64>) {
        let pos = |p: f64| {
            let r = 20.0 * (1.0 + 0.15 * (2.0 * p).cos() + 0.05 * (3.0 * p).sin());
            [r * p.cos(), r * p.sin()]
        };
        let m = 400 * n;
        let mut s = vec![0.0];
        for i in 0..m {
            let (a, b) = (pos(2.0 * PI * i as f64 / m as f64), pos(2.0 * PI * (i + 1) as f64 / m as f64));
            s.push(s[i] + super::super::dist(a, b));
        }
        let total = s[m];
        let mut j = 0;
        let mut phis = Vec::new();
        let pts = (0..n)
            .map(|k| {
                let target = total * k as f64 / n as f64;
                while s[j + 1] < target {
                    j += 1;
                }
                let phi = 2.0 * PI * (j as f64 + (target - s[j]) / (s[j + 1] - s[j])) / m as f64;
                phis.push(phi);
                pos(phi)
            })
            .collect();
        (pts, phis)
    }

    #[test]
    fn bending_force_density_converges_at_second_order() {
        let mech = Mechanics { kappa: 1.0, kappa_p: 0.0, kappa_a: 0.0 };
        let mut errs = Vec::new();
        let mut spacings = Vec::new();
        for n in [126usize, 252, 504] {
            let (pts, phis) = wobbly_arclength(n);
            let mut mem = Membrane::from_nodes(pts);
            mem.internal_forces(&mech);
            let ds = mem.perimeter() / n as f64;
            let (mut err, mut scale): (f64, f64) = (0.0, 0.0);
            for k in 0..n {
                let lbar = 0.5
                    * (super::super::dist(mem.pos[(k + n - 1) % n], mem.pos[k])
                        + super::super::dist(mem.pos[k], mem.pos[(k + 1) % n]));
                let exact = continuum_bending(phis[k]);
                let f = [mem.force[k][0] / lbar, mem.force[k][1] / lbar];
                err = err.max((f[0] - exact[0]).abs().max((f[1] - exact[1]).abs()));
                scale = scale.max(exact[0].abs().max(exact[1].abs()));
            }
            errs.push(err / scale);
            spacings.push(ds);
        }
        let order = (errs[0] / errs[2]).ln() / (spacings[0] / spacings[2]).ln();
        // O(ds²) ([VN]: 4.9 %, 1.2 %, 0.31 % at ds = 1, 0.5, 0.25).
        assert!((order - 2.0).abs() < 0.2, "order {order:.3}, errors {errs:?} at ds {spacings:?}");
        assert!(errs[0] < 0.06, "error at ds = 1: {:e}", errs[0]);
    }
}
