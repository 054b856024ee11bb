//! A picture of a packing (PNG): 2D disks as they are; 3D spheres seen from −y (x to the right,
//! z up), nearer ones drawn over farther ones and lit by depth; the walls as lines (those facing
//! the viewer left out). Colour follows the radius, the speed or the contact force, with a
//! colour bar and its scale below the picture.

use crate::boundary::Wall;
use crate::math::Dim;
use crate::state::Particles;
use plotters::prelude::*;
use std::path::Path;

/// What the colours show.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Colouring {
    Radius,
    /// |U|.
    Speed,
    /// |F|, the resultant contact force of the last evaluation.
    Force,
}

impl Colouring {
    fn of<D: Dim>(self, p: &Particles<D>, i: usize) -> f64 {
        match self {
            Colouring::Radius => p.radius[i],
            Colouring::Speed => D::norm(p.velocity[i]),
            Colouring::Force => D::norm(p.force[i]),
        }
    }

    fn label(self) -> &'static str {
        match self {
            Colouring::Radius => "radius (m)",
            Colouring::Speed => "speed (m/s)",
            Colouring::Force => "resultant contact force (N)",
        }
    }
}

/// Height of the colour bar's strip below the picture, pixels.
const LEGEND: u32 = 40;

/// Colour of t in [0, 1]: blue (low) to orange (high), times `light`.
fn colour(t: f64, light: f64) -> [u8; 3] {
    let (a, b) = ([40.0, 90.0, 200.0], [240.0, 140.0, 40.0]);
    let mut c = [0u8; 3];
    for k in 0..3 {
        c[k] = ((a[k] + (b[k] - a[k]) * t) * light).clamp(0.0, 255.0) as u8;
    }
    c
}

/// Renders `p` with its `walls` at `time` (s) into a PNG `width` pixels wide (the height follows
/// the packing's aspect, plus the colour bar's strip), coloured by `colouring`: radius from the
/// smallest to the largest, speed and force from 0 to the largest.
pub fn render<D: Dim>(p: &Particles<D>, walls: &[Wall<D>], time: f64, colouring: Colouring, path: &Path, width: u32) -> std::io::Result<()> {
    let (h_axis, v_axis, depth) = if D::DIM == 2 { (0, 1, None) } else { (0, 2, Some(1)) };
    let xyz: Vec<[f64; 3]> = p.position.iter().map(|&x| D::to_xyz(x)).collect();
    // The packing's extent along axis a: (min of x − r, max of x + r).
    let extent = |a: usize| {
        xyz.iter().zip(&p.radius).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (x, r)| (lo.min(x[a] - r), hi.max(x[a] + r)))
    };
    let ((x0, x1), (y0, y1)) = (extent(h_axis), extent(v_axis));
    let scale = width as f64 / (x1 - x0);
    let height = ((y1 - y0) * scale).ceil().max(1.0);
    let pixels = width as f64 * (height + LEGEND as f64);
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
    let mut image = vec![255u8; width as usize * (height + LEGEND) as usize * 3];
    let values: Vec<f64> = (0..p.len()).map(|i| colouring.of(p, i)).collect();
    let largest = values.iter().fold(0.0f64, |a, &b| a.max(b));
    let (lo, hi) = match colouring {
        Colouring::Radius => (values.iter().fold(f64::INFINITY, |a, &b| a.min(b)), largest),
        _ => (0.0, largest),
    };
    let mut order: Vec<usize> = (0..p.len()).collect();
    let (d0, d1) = match depth {
        Some(d) => {
            order.sort_by(|&a, &b| xyz[b][d].total_cmp(&xyz[a][d]));
            extent(d)
        }
        None => (0.0, 1.0),
    };
    for i in order {
        let t = if hi > lo { (values[i] - lo) / (hi - lo) } else { 0.5 };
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
    // The colour bar: the gradient over half the width, from 10 pixels in.
    let (bar0, bar1, bar_y) = (10u32.min(width), (10 + width / 2).min(width), height + 6);
    for px in bar0..bar1 {
        let c = colour((px - bar0) as f64 / (bar1 - bar0).max(1) as f64, 1.0);
        for py in bar_y..bar_y + 12 {
            let k = (py as usize * width as usize + px as usize) * 3;
            image[k..k + 3].copy_from_slice(&c);
        }
    }
    {
        super::plot::register_font();
        let root = BitMapBackend::with_buffer(&mut image, (width, height + LEGEND)).into_drawing_area();
        let pixel = |x: f64, y: f64| (((x - x0) * scale) as i32, ((y1 - y) * scale) as i32);
        for wall in walls {
            let (n, q) = (D::to_xyz(wall.normal), D::to_xyz(wall.point_at(time)));
            if let Some([a, b]) = trace((n[h_axis], n[v_axis]), (q[h_axis], q[v_axis]), (x0, x1), (y0, y1)) {
                root.draw(&PathElement::new(vec![pixel(a.0, a.1), pixel(b.0, b.1)], BLACK.stroke_width(2))).map_err(super::plot::err)?;
            }
        }
        let text = ("sans-serif", 13).into_font().color(&BLACK);
        let y = bar_y as i32 + 14;
        root.draw_text(&format!("{:.3e}", lo), &text, (bar0 as i32, y)).map_err(super::plot::err)?;
        root.draw_text(&format!("{:.3e}", hi), &text, (bar1 as i32 - 60, y)).map_err(super::plot::err)?;
        root.draw_text(colouring.label(), &text, (bar1 as i32 + 10, bar_y as i32)).map_err(super::plot::err)?;
        root.present().map_err(super::plot::err)?;
    }
    super::write_png(path, width, height + LEGEND, &image)
}

/// Where the line n·(x − q) = 0 of the view plane crosses the box [x0, x1] × [y0, y1]: its two
/// ends, or none when it misses the box or the plane faces the viewer (n has no part in view).
fn trace(n: (f64, f64), q: (f64, f64), (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> Option<[(f64, f64); 2]> {
    let c = n.0 * q.0 + n.1 * q.1;
    let mut ends: Vec<(f64, f64)> = vec![];
    if n.1.abs() > 1e-12 {
        ends.extend([x0, x1].map(|x| (x, (c - n.0 * x) / n.1)).into_iter().filter(|p| p.1 >= y0 && p.1 <= y1));
    }
    if n.0.abs() > 1e-12 {
        ends.extend([y0, y1].map(|y| ((c - n.1 * y) / n.0, y)).into_iter().filter(|p| p.0 >= x0 && p.0 <= x1));
    }
    ends.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    Some([*ends.first()?, *ends.last()?])
}
