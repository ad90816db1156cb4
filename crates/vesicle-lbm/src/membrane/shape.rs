//! Membrane geometry: the initial ellipse, and polygon area, perimeter and centroid.
//!
//! R0 is the perimeter radius P/(2π) (DESIGN.md §2); the reduced area (swelling degree) is
//! Δ = 4πA/P² ∈ (0, 1], so an ellipse of perimeter 2πR0 and reduced area Δ encloses A = Δ π R0².
use std::f64::consts::PI;

/// Perimeter of an ellipse with semi-axes a, b, by the arithmetic–geometric mean
/// (P = 2π (a² − Σ_n 2^{n−1} c_n²) / AGM(a, b), c_0² = a² − b², c_{n+1} = (a_n − b_n)/2),
/// exact to round-off after a handful of iterations.
pub fn ellipse_perimeter(a: f64, b: f64) -> f64 {
    let (mut an, mut bn) = (a.max(b), a.min(b));
    let mut sum = 0.5 * (an * an - bn * bn);
    let mut pow = 0.5;
    let top = an;
    for _ in 0..64 {
        let cn = 0.5 * (an - bn);
        if cn.abs() <= 1e-17 * top {
            break;
        }
        let (a1, b1) = (0.5 * (an + bn), (an * bn).sqrt());
        pow *= 2.0;
        sum += pow * cn * cn;
        an = a1;
        bn = b1;
    }
    2.0 * PI * (top * top - sum) / an
}

/// Semi-axes (a ≥ b) of the ellipse with perimeter `perimeter` and reduced area `delta`.
pub fn ellipse_axes(perimeter: f64, delta: f64) -> (f64, f64) {
    // Δ(r) = 4π·πab/P² for b = r a is scale free and increases monotonically from 0 to 1.
    let reduced = |r: f64| 4.0 * PI * PI * r / ellipse_perimeter(1.0, r).powi(2);
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    if delta >= 1.0 {
        lo = 1.0;
    } else {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if reduced(mid) < delta {
                lo = mid;
            } else {
                hi = mid;
            }
        }
    }
    let r = if delta >= 1.0 { 1.0 } else { 0.5 * (lo + hi) };
    let a = perimeter / ellipse_perimeter(1.0, r);
    (a, r * a)
}

/// Nodes of an ellipse of perimeter 2π·`r0` and reduced area `delta`, counter-clockwise and
/// equally spaced in arclength, `round(2π r0 / spacing)` of them (at least 8), centred at
/// `centre`, long axis at `angle` radians from +x.
pub fn ellipse_nodes(r0: f64, delta: f64, spacing: f64, centre: [f64; 2], angle: f64) -> Vec<[f64; 2]> {
    let perimeter = 2.0 * PI * r0;
    let n = ((perimeter / spacing).round() as usize).max(8);
    let (a, b) = ellipse_axes(perimeter, delta);
    // Arclength table on a fine parameter grid; invert by linear interpolation. The table error
    // is O((2π/M)²) relative, ~1e-9 at M = 64 N for N ≥ 100.
    let m = 64 * n;
    let point = |t: f64| [a * t.cos(), b * t.sin()];
    let mut s = Vec::with_capacity(m + 1);
    s.push(0.0);
    for i in 0..m {
        let (t0, t1) = (2.0 * PI * i as f64 / m as f64, 2.0 * PI * (i + 1) as f64 / m as f64);
        let (p0, p1) = (point(t0), point(t1));
        s.push(s[i] + ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt());
    }
    let total = s[m];
    let (ca, sa) = (angle.cos(), angle.sin());
    let at = |target: f64| {
        let t = param_at(&s, target, m);
        let p = point(t);
        [centre[0] + ca * p[0] - sa * p[1], centre[1] + sa * p[0] + ca * p[1]]
    };
    // Equal arclength leaves chords unequal by O((c ds)²/24) (~1e-3 here). A few fixed-point
    // passes move the arclength targets until the chords — the rest lengths of the springs —
    // agree to ~1e-12, so the rest state is uniform.
    let mut targets: Vec<f64> = (0..n).map(|k| total * k as f64 / n as f64).collect();
    let mut nodes: Vec<[f64; 2]> = targets.iter().map(|&t| at(t)).collect();
    for _ in 0..30 {
        let chords: Vec<f64> = (0..n).map(|k| super::dist(nodes[k], nodes[(k + 1) % n])).collect();
        let mean = chords.iter().sum::<f64>() / n as f64;
        if chords.iter().all(|c| (c / mean - 1.0).abs() < 1e-13) {
            break;
        }
        // Lengthen short segments (and shorten long ones) by their defect in arclength; node k
        // moves by the accumulated defect of the segments before it (node 0 stays).
        let mut shift = 0.0;
        for k in 1..n {
            shift += mean - chords[k - 1];
            targets[k] += shift;
        }
        nodes = targets.iter().map(|&t| at(t)).collect();
    }
    nodes
}

/// Parameter t ∈ [0, 2π) at arclength `target` of the table `s` (m intervals).
fn param_at(s: &[f64], target: f64, m: usize) -> f64 {
    let target = target.rem_euclid(s[m]);
    // Binary search for the interval s[j] ≤ target < s[j+1].
    let j = match s.binary_search_by(|v| v.partial_cmp(&target).expect("finite arclength")) {
        Ok(j) => j.min(m - 1),
        Err(j) => j.saturating_sub(1).min(m - 1),
    };
    let frac = (target - s[j]) / (s[j + 1] - s[j]);
    2.0 * PI * (j as f64 + frac) / m as f64
}

/// Signed area ½ Σ (x_k y_{k+1} − x_{k+1} y_k), positive for counter-clockwise nodes.
pub fn polygon_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    0.5 * (0..n).map(|k| cross(p[k], p[super::next(k, n)])).sum::<f64>()
}

/// Perimeter Σ |X_{k+1} − X_k|.
pub fn polygon_perimeter(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n).map(|k| super::dist(p[k], p[super::next(k, n)])).sum()
}

/// Centroid of the enclosed area (Green's theorem).
pub fn area_centroid(p: &[[f64; 2]]) -> [f64; 2] {
    let n = p.len();
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let (p0, p1) = (p[k], p[(k + 1) % n]);
        let cr = cross(p0, p1);
        a += cr;
        cx += (p0[0] + p1[0]) * cr;
        cy += (p0[1] + p1[1]) * cr;
    }
    [cx / (3.0 * a), cy / (3.0 * a)]
}

/// Reduced area Δ = 4πA/P² of a polygon.
pub fn reduced_area(p: &[[f64; 2]]) -> f64 {
    4.0 * PI * polygon_area(p) / polygon_perimeter(p).powi(2)
}

#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agm_perimeter_matches_a_fine_polygon_and_the_circle() {
        assert!((ellipse_perimeter(3.0, 3.0) - 6.0 * PI).abs() < 1e-13);
        // A 10⁶-gon inscribed in the ellipse underestimates P by O(P (2π/M)²/24) ~ 1e-12.
        let (a, b) = (20.0, 7.0);
        let m = 1_000_000;
        let p: Vec<[f64; 2]> = (0..m)
            .map(|i| {
                let t = 2.0 * PI * i as f64 / m as f64;
                [a * t.cos(), b * t.sin()]
            })
            .collect();
        let rel = (polygon_perimeter(&p) / ellipse_perimeter(a, b) - 1.0).abs();
        assert!(rel < 1e-10, "AGM vs polygon: {rel:e}");
    }

    #[test]
    fn ellipse_has_the_requested_perimeter_and_reduced_area() {
        for delta in [0.6, 0.7, 0.8, 0.9, 0.99, 1.0] {
            let r0 = 20.0;
            let (a, b) = ellipse_axes(2.0 * PI * r0, delta);
            let p = ellipse_perimeter(a, b);
            assert!((p / (2.0 * PI * r0) - 1.0).abs() < 1e-12);
            assert!((4.0 * PI * PI * a * b / (p * p) - delta).abs() < 1e-12, "delta {delta}");
        }
    }

    #[test]
    fn ellipse_nodes_are_ccw_equally_spaced_and_close_to_the_ellipse() {
        let (r0, delta) = (20.0, 0.8);
        let p = ellipse_nodes(r0, delta, 1.0, [50.0, 40.0], 0.3);
        assert_eq!(p.len(), 126); // round(2π·20)
        assert!(polygon_area(&p) > 0.0);
        let n = p.len();
        let l: Vec<f64> = (0..n).map(|k| super::super::dist(p[k], p[(k + 1) % n])).collect();
        let mean = l.iter().sum::<f64>() / n as f64;
        let spread = l.iter().map(|v| (v / mean - 1.0).abs()).fold(0.0, f64::max);
        // Chords equalised by the fixed-point passes (limited by the arclength table, linear
        // interpolation of a 64N-point table: ~1e-9).
        assert!(spread < 1e-8, "segment lengths vary by {spread:e}");
        // The inscribed polygon loses O((c ds)²/24) of perimeter and area.
        assert!((polygon_perimeter(&p) / (2.0 * PI * r0) - 1.0).abs() < 1e-3);
        assert!((reduced_area(&p) / delta - 1.0).abs() < 2e-3);
        let c = area_centroid(&p);
        assert!((c[0] - 50.0).abs() < 1e-9 && (c[1] - 40.0).abs() < 1e-9);
    }
}
