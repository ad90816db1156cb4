//! Inclination angle θ of a vesicle from the second moments of its enclosed area (Green's
//! theorem, exact for the polygon; robust to non-uniform node spacing, numerics.md §5):
//!
//! T = [[∫x², ∫xy], [∫xy, ∫y²]] about the centroid, θ = ½ atan2(2 T_xy, T_xx − T_yy),
//! in degrees, in (−90°, 90°], counter-clockwise from the flow direction +x.

/// Central second moments (T_xx, T_xy, T_yy) of the area enclosed by a counter-clockwise polygon.
pub fn area_moments(p: &[[f64; 2]]) -> (f64, f64, f64) {
    let n = p.len();
    // Work relative to the first node: unwrapped coordinates can be large, and the central
    // moments are differences of large terms otherwise.
    let o = p[0];
    let (mut a, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..n {
        let (x0, y0) = (p[k][0] - o[0], p[k][1] - o[1]);
        let (x1, y1) = (p[(k + 1) % n][0] - o[0], p[(k + 1) % n][1] - o[1]);
        let cr = x0 * y1 - x1 * y0;
        a += cr;
        sx += (x0 + x1) * cr;
        sy += (y0 + y1) * cr;
        sxx += (x0 * x0 + x0 * x1 + x1 * x1) * cr;
        syy += (y0 * y0 + y0 * y1 + y1 * y1) * cr;
        sxy += (x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) * cr;
    }
    let area = 0.5 * a;
    let (cx, cy) = (sx / (6.0 * area), sy / (6.0 * area));
    (sxx / 12.0 - area * cx * cx, sxy / 24.0 - area * cx * cy, syy / 12.0 - area * cy * cy)
}

/// Inclination in degrees, (−90°, 90°].
pub fn inclination_deg(p: &[[f64; 2]]) -> f64 {
    let (txx, txy, tyy) = area_moments(p);
    let theta = 0.5 * (2.0 * txy).atan2(txx - tyy).to_degrees();
    if theta <= -90.0 {
        theta + 180.0
    } else {
        theta
    }
}

/// Aspect ratio a/b = √(λ_max/λ_min) of the area moment tensor.
pub fn aspect_ratio(p: &[[f64; 2]]) -> f64 {
    let (txx, txy, tyy) = area_moments(p);
    let (m, d) = (0.5 * (txx + tyy), (0.25 * (txx - tyy).powi(2) + txy * txy).sqrt());
    ((m + d) / (m - d)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::membrane::shape::ellipse_nodes;

    #[test]
    fn inclination_of_rotated_ellipses_with_clustered_nodes() {
        // Strongly clustered nodes (numerics.md §5: the area moments give 0.3002 rad at N = 40).
        for deg in [-89.0_f64, -45.0, -10.0, 0.0, 17.2, 60.0, 90.0] {
            let th = deg.to_radians();
            let n = 126;
            let p: Vec<[f64; 2]> = (0..n)
                .map(|k| {
                    let t = 2.0 * std::f64::consts::PI * (k as f64 + 0.45 * (k as f64 * 0.7).sin()) / n as f64;
                    let (x, y) = (18.0 * t.cos(), 10.0 * t.sin());
                    [1e4 + th.cos() * x - th.sin() * y, 40.0 + th.sin() * x + th.cos() * y]
                })
                .collect();
            let got = inclination_deg(&p);
            let diff = (got - deg + 90.0).rem_euclid(180.0) - 90.0;
            // A 126-gon inscribed in the ellipse: its moments are those of the ellipse to
            // O((2π/N)²), and symmetric errors do not rotate the axes: 0.01° is generous.
            assert!(diff.abs() < 0.01, "{deg}° measured as {got}°");
        }
    }

    #[test]
    fn ellipse_aspect_ratio_and_angle_from_the_shape_builder() {
        let p = ellipse_nodes(20.0, 0.8, 1.0, [0.0, 0.0], 30f64.to_radians());
        assert!((inclination_deg(&p) - 30.0).abs() < 1e-6);
        let (a, b) = crate::membrane::shape::ellipse_axes(2.0 * std::f64::consts::PI * 20.0, 0.8);
        assert!((aspect_ratio(&p) / (a / b) - 1.0).abs() < 1e-3);
    }
}
