//! An SVG picture of one snapshot: the channel to scale, the pressure field as background
//! (blue below, red above the mean; at most 160 × 160 tiles), the walls, and the membranes
//! (wrapped periodically into the channel).
use std::fmt::Write;
use vesicle_lbm::simulation::Snapshot;

fn colour(t: f64) -> String {
    // t in [−1, 1]: blue – white – red.
    let t = t.clamp(-1.0, 1.0);
    let (r, g, b) = if t < 0.0 {
        (255.0 * (1.0 + t), 255.0 * (1.0 + t), 255.0)
    } else {
        (255.0, 255.0 * (1.0 - t), 255.0 * (1.0 - t))
    };
    format!("#{:02x}{:02x}{:02x}", r as u8, g as u8, b as u8)
}

/// Caption strip below the channel (pixels).
const CAPTION: f64 = 24.0;

/// Height in pixels of `snapshot(s, width)`.
pub fn snapshot_height(s: &Snapshot, width: f64) -> f64 {
    s.ly as f64 * width / s.lx as f64 + CAPTION
}

/// The SVG text, `width` pixels wide.
pub fn snapshot(s: &Snapshot, width: f64) -> String {
    let (lx, ly) = (s.lx as f64, s.ly as f64);
    let scale = width / lx;
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{:.0}" viewBox="0 0 {lx} {}">"#,
        snapshot_height(s, width),
        ly + CAPTION / scale
    );
    let _ = writeln!(o, r#"<rect x="0" y="0" width="{lx}" height="{ly}" fill="white"/>"#);
    // y up in the simulation, down in SVG: draw in a flipped group; wall planes at −½ and ly − ½.
    let _ = writeln!(o, r#"<g transform="translate(0.5 {}) scale(1 -1)">"#, ly - 0.5);
    if let Some(p) = s.fields.as_ref().and_then(|f| f.pressure.as_ref()) {
        let tiles = 160usize;
        let (bx, by) = (p.nx.div_ceil(tiles).max(1), p.ny.div_ceil(tiles).max(1));
        let mean = p.data.iter().sum::<f64>() / p.data.len() as f64;
        let amp = p.data.iter().map(|v| (v - mean).abs()).fold(0.0, f64::max).max(1e-300);
        for ty in (0..p.ny).step_by(by) {
            for tx in (0..p.nx).step_by(bx) {
                let mut acc = 0.0;
                let mut n = 0.0;
                for y in ty..(ty + by).min(p.ny) {
                    for x in tx..(tx + bx).min(p.nx) {
                        acc += p.data[y * p.nx + x];
                        n += 1.0;
                    }
                }
                let _ = writeln!(
                    o,
                    r#"<rect x="{}" y="{}" width="{bx}" height="{by}" fill="{}"/>"#,
                    tx as f64 - 0.5,
                    ty as f64 - 0.5,
                    colour((acc / n - mean) / amp)
                );
            }
        }
    }
    for v in &s.vesicles {
        // Draw the outline and its periodic images that overlap the channel.
        for shift in [-lx, 0.0, lx] {
            let pts: Vec<String> = v.x.iter().zip(&v.y).map(|(x, y)| format!("{:.2},{:.2}", x + shift, y)).collect();
            let _ = writeln!(
                o,
                r##"<polygon points="{}" fill="#2e7d32" fill-opacity="0.25" stroke="#1b5e20" stroke-width="{:.3}"/>"##,
                pts.join(" "),
                1.5 / scale
            );
        }
    }
    let _ = writeln!(o, "</g>");
    let _ = writeln!(
        o,
        r##"<rect x="0" y="0" width="{lx}" height="{ly}" fill="none" stroke="#333" stroke-width="{:.3}"/>"##,
        2.0 / scale
    );
    let _ = writeln!(
        o,
        r##"<text x="1" y="{:.2}" font-family="sans-serif" font-size="{:.2}" fill="#222">γt = {:.2}, {} vesicle(s), {}×{} lattice; colour: pressure</text>"##,
        ly + 16.0 / scale,
        12.0 / scale,
        s.strain,
        s.vesicles.len(),
        s.lx,
        s.ly
    );
    o.push_str("</svg>\n");
    o
}
