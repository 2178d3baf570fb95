//! Height (bump) maps to normals: `n = normalize(-K dh/dx, -K dh/dy, 1)` in the Y-up frame,
//! with central differences (one-sided at clamped edges) and heights in [0, 1] per texel.

use glam::Vec3;
use rayon::prelude::*;

use crate::error::{Error, Param, Result};
use crate::input::RawImage;
use crate::mip::EdgeMode;
use crate::normal::NormalMap;

/// Refuse a slope scale that is not a positive number.
pub fn check_scale(scale: f32) -> Result<()> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::invalid(
            Param::HeightScale,
            format!("{scale} must be a positive number"),
        ));
    }
    Ok(())
}

/// Convert a height map to normals. `scale` is the height, in texels, of a full-range step
/// (height 0 to 1). Colour images use their mean of R, G, B as height.
pub fn normals_from_height(raw: &RawImage, scale: f32, edge: EdgeMode) -> Result<NormalMap> {
    check_scale(scale)?;
    let (w, h) = (raw.width as usize, raw.height as usize);
    let grey_channels = if raw.has_color() { 3 } else { 1 };
    let heights: Vec<f32> = (0..w * h)
        .map(|i| {
            let v =
                (0..grey_channels).map(|c| raw.sample(i, c)).sum::<f32>() / grey_channels as f32;
            if v.is_finite() { v } else { 0.0 }
        })
        .collect();
    let at = |x: isize, y: isize| -> f32 {
        let (x, y) = match edge {
            EdgeMode::Wrap => (
                x.rem_euclid(w as isize) as usize,
                y.rem_euclid(h as isize) as usize,
            ),
            EdgeMode::Clamp => (
                x.clamp(0, w as isize - 1) as usize,
                y.clamp(0, h as isize - 1) as usize,
            ),
        };
        heights[y * w + x]
    };
    let data: Vec<Vec3> = (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let at = &at;
            (0..w).map(move |x| {
                let (xi, yi) = (x as isize, y as isize);
                // Distance between the two samples (2 inside, 1 at a clamped edge, 0 for size 1).
                let span = |lo: isize, hi: isize, n: usize| match edge {
                    EdgeMode::Wrap if n > 1 => 2.0,
                    _ => (hi.clamp(0, n as isize - 1) - lo.clamp(0, n as isize - 1)) as f32,
                };
                let sx = span(xi - 1, xi + 1, w);
                let sy = span(yi - 1, yi + 1, h);
                let dhdx = if sx > 0.0 {
                    (at(xi + 1, yi) - at(xi - 1, yi)) / sx
                } else {
                    0.0
                };
                // Rows go down, +Y goes up.
                let dhdy = if sy > 0.0 {
                    -(at(xi, yi + 1) - at(xi, yi - 1)) / sy
                } else {
                    0.0
                };
                Vec3::new(-scale * dhdx, -scale * dhdy, 1.0).normalize()
            })
        })
        .collect();
    NormalMap::new(raw.width, raw.height, data)
}
