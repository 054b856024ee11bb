//! A picture of a packing (PNG): 2D disks as they are; 3D spheres seen from −y (x to the right,
//! z up), nearer ones drawn over farther ones and lit by depth. Colour follows the radius.

use crate::math::Dim;
use crate::state::Particles;
use std::path::Path;

/// Colour of a radius r in [r_min, r_max]: blue (small) to orange (large), times `light`.
fn colour(t: f64, light: f64) -> [u8; 3] {
    let (a, b) = ([40.0, 90.0, 200.0], [240.0, 140.0, 40.0]);
    let mut c = [0u8; 3];
    for k in 0..3 {
        c[k] = ((a[k] + (b[k] - a[k]) * t) * light).clamp(0.0, 255.0) as u8;
    }
    c
}

/// Renders `p` into a PNG `width` pixels wide (the height follows the packing's aspect).
pub fn render<D: Dim>(p: &Particles<D>, path: &Path, width: u32) -> std::io::Result<()> {
    let (h_axis, v_axis, depth) = if D::DIM == 2 { (0, 1, None) } else { (0, 2, Some(1)) };
    let xyz: Vec<[f64; 3]> = p.position.iter().map(|&x| D::to_xyz(x)).collect();
    // The packing's extent along axis a: (min of x − r, max of x + r).
    let extent = |a: usize| {
        xyz.iter().zip(&p.radius).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (x, r)| (lo.min(x[a] - r), hi.max(x[a] + r)))
    };
    let ((x0, x1), (y0, y1)) = (extent(h_axis), extent(v_axis));
    let scale = width as f64 / (x1 - x0);
    let height = ((y1 - y0) * scale).ceil().max(1.0);
    let pixels = width as f64 * height;
    if width == 0 || !(pixels <= crate::limits::MAX_IMAGE_PIXELS as f64) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "--width {width} makes a {width} × {height} picture, {pixels:.3e} pixels; sable draws at most {} (and at least one column)",
                crate::limits::MAX_IMAGE_PIXELS
            ),
        ));
    }
    let height = height as u32;
    let mut image = vec![255u8; width as usize * height as usize * 3];
    let (r_min, r_max) = p.radius.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    let mut order: Vec<usize> = (0..p.len()).collect();
    let (d0, d1) = match depth {
        Some(d) => {
            order.sort_by(|&a, &b| xyz[b][d].total_cmp(&xyz[a][d]));
            extent(d)
        }
        None => (0.0, 1.0),
    };
    for i in order {
        let t = if r_max > r_min { (p.radius[i] - r_min) / (r_max - r_min) } else { 0.5 };
        let light = depth.map_or(1.0, |d| 1.0 - 0.6 * (xyz[i][d] - d0) / (d1 - d0).max(f64::MIN_POSITIVE));
        let (cx, cy, rr) = ((xyz[i][h_axis] - x0) * scale, (y1 - xyz[i][v_axis]) * scale, p.radius[i] * scale);
        let (px0, px1) = ((cx - rr).floor().max(0.0) as u32, ((cx + rr).ceil() as u32).min(width));
        let (py0, py1) = ((cy - rr).floor().max(0.0) as u32, ((cy + rr).ceil() as u32).min(height));
        for py in py0..py1 {
            for px in px0..px1 {
                let (dx, dy) = (px as f64 + 0.5 - cx, py as f64 + 0.5 - cy);
                let d2 = (dx * dx + dy * dy) / (rr * rr);
                if d2 <= 1.0 {
                    // A dark rim, and in 3D a little spherical shading.
                    let shade = if d2 > 0.85 { 0.35 } else if depth.is_some() { 1.0 - 0.3 * d2 } else { 1.0 };
                    let c = colour(t, light * shade);
                    let k = (py as usize * width as usize + px as usize) * 3;
                    image[k..k + 3].copy_from_slice(&c);
                }
            }
        }
    }
    super::write_png(path, width, height, &image)
}
