//! compare.png: C | LCB | LBB | reference side by side, labelled, with 4x insets of a
//! silhouette (where bleed and halo show) and of the brightest highlight (where aliasing
//! shows), and beneath, each mode's specular alone against the reference's specular (like
//! with like: the reference has no scattering, so the lit frames' difference would show the
//! scattering, not the filtering), under the reference its specular itself.

use image::{Rgb, RgbImage, RgbaImage, imageops};
use plotters::prelude::*;

/// Side of an inset's crop, in pixels of the frame (shown 4x).
const CROP: u32 = 32;
const ZOOM: u32 = 4;

/// The sheet of `panels` (name, image; the last is the reference) and their `speculars`
/// (the same frames' specular alone, in the same order), `mask` the object's pixels. Labels
/// need the DejaVu font; without it the sheet is written unlabelled.
pub fn sheet(panels: &[(&str, &RgbaImage)], speculars: &[&RgbaImage], mask: &[bool]) -> RgbImage {
    let (w, h) = panels[0].1.dimensions();
    let reference = panels.last().expect("a reference").1;
    let (pw, ph) = (w / 2, h / 2);
    let inset = CROP * ZOOM;
    let silhouette = silhouette_point(mask, w, h);
    let highlight = brightest(reference, mask);
    let rows = [ph, inset, ph];
    let width = (panels.len() as u32 * pw).max(panels.len() as u32 * 2 * inset);
    let col = width / panels.len() as u32;
    let mut out = RgbImage::from_pixel(width, rows.iter().sum::<u32>() + 3 * LABEL, Rgb([255; 3]));
    for (i, (_, img)) in panels.iter().enumerate() {
        let x = i as u32 * col;
        let small = imageops::resize(*img, pw, ph, imageops::FilterType::Triangle);
        paste(&mut out, &small, x, LABEL);
        for (k, at) in [silhouette, highlight].into_iter().enumerate() {
            let zoom = crop_zoom(img, at);
            paste(&mut out, &zoom, x + k as u32 * inset, ph + 2 * LABEL);
        }
        let reference_spec = speculars.last().expect("the reference's specular");
        let shown = if i + 1 < panels.len() {
            difference(speculars[i], reference_spec, 4.0)
        } else {
            (*reference_spec).clone()
        };
        let small = imageops::resize(&shown, pw, ph, imageops::FilterType::Triangle);
        paste(&mut out, &small, x, ph + inset + 3 * LABEL);
    }
    let names: Vec<&str> = panels.iter().map(|p| p.0).collect();
    let _ = label(
        &mut out,
        &names,
        col,
        [0, ph + LABEL, ph + inset + 2 * LABEL],
    );
    out
}

/// Height of a label strip.
const LABEL: u32 = 22;

fn label(
    out: &mut RgbImage,
    names: &[&str],
    col: u32,
    strips: [u32; 3],
) -> Result<(), Box<dyn std::error::Error>> {
    crate::font::sans()?;
    let (w, h) = out.dimensions();
    let root = BitMapBackend::with_buffer(out.as_mut(), (w, h)).into_drawing_area();
    let style = ("sans-serif", 16).into_font().color(&BLACK);
    for (i, name) in names.iter().enumerate() {
        let x = (i as u32 * col + 6) as i32;
        let last = i + 1 == names.len();
        root.draw(&Text::new(
            name.to_string(),
            (x, strips[0] as i32 + 3),
            style.clone(),
        ))?;
        root.draw(&Text::new(
            format!("{name}: silhouette, highlight (4x)"),
            (x, strips[1] as i32 + 3),
            style.clone(),
        ))?;
        let below = if last {
            "reference: specular".to_string()
        } else {
            format!("|{name} - reference| specular x4")
        };
        root.draw(&Text::new(below, (x, strips[2] as i32 + 3), style.clone()))?;
    }
    root.present()?;
    Ok(())
}

fn paste(out: &mut RgbImage, img: &RgbaImage, x: u32, y: u32) {
    let rgb = image::DynamicImage::ImageRgba8(img.clone()).to_rgb8();
    imageops::replace(out, &rgb, x as i64, y as i64);
}

/// A pixel on the object's left silhouette, half-way down its rows.
fn silhouette_point(mask: &[bool], w: u32, h: u32) -> (u32, u32) {
    let rows: Vec<u32> = (0..h)
        .filter(|&y| (0..w).any(|x| mask[(y * w + x) as usize]))
        .collect();
    let y = rows.get(rows.len() / 2).copied().unwrap_or(h / 2);
    let x = (0..w)
        .find(|&x| mask[(y * w + x) as usize])
        .unwrap_or(w / 2);
    (x, y)
}

/// The brightest pixel of `img` on the object.
fn brightest(img: &RgbaImage, mask: &[bool]) -> (u32, u32) {
    let w = img.width();
    let mut best = (0u32, (w / 2, img.height() / 2));
    for (i, p) in img.pixels().enumerate() {
        let l = p[0] as u32 + p[1] as u32 + p[2] as u32;
        if mask[i] && l > best.0 {
            best = (l, (i as u32 % w, i as u32 / w));
        }
    }
    best.1
}

/// The `CROP`-pixel square around `at` (kept inside the frame), zoomed `ZOOM`x by pixel
/// replication.
fn crop_zoom(img: &RgbaImage, (cx, cy): (u32, u32)) -> RgbaImage {
    let (w, h) = img.dimensions();
    let x0 = cx.saturating_sub(CROP / 2).min(w.saturating_sub(CROP));
    let y0 = cy.saturating_sub(CROP / 2).min(h.saturating_sub(CROP));
    let crop = imageops::crop_imm(img, x0, y0, CROP.min(w), CROP.min(h)).to_image();
    imageops::resize(
        &crop,
        crop.width() * ZOOM,
        crop.height() * ZOOM,
        imageops::FilterType::Nearest,
    )
}

fn difference(a: &RgbaImage, b: &RgbaImage, scale: f32) -> RgbaImage {
    RgbaImage::from_fn(a.width(), a.height(), |x, y| {
        let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
        let d = |c: usize| ((p[c] as f32 - q[c] as f32).abs() * scale).min(255.0) as u8;
        image::Rgba([d(0), d(1), d(2), 255])
    })
}

/// spec_compare.png: the specular images `panels` (name, image) side by side, each cropped to
/// the object's bounding box in `mask` (with a margin), labelled beneath.
pub fn strip(panels: &[(&str, &RgbaImage)], mask: &[bool]) -> RgbImage {
    let (w, h) = panels[0].1.dimensions();
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for y in 0..h {
        for x in 0..w {
            if mask[(y * w + x) as usize] {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            }
        }
    }
    if x1 < x0 {
        (x0, y0, x1, y1) = (0, 0, w - 1, h - 1);
    }
    let m = 8;
    let (x0, y0) = (x0.saturating_sub(m), y0.saturating_sub(m));
    let (cw, ch) = ((x1 + m + 1).min(w) - x0, (y1 + m + 1).min(h) - y0);
    let mut out = RgbImage::from_pixel(cw * panels.len() as u32, ch + LABEL, Rgb([255; 3]));
    for (i, (_, img)) in panels.iter().enumerate() {
        let crop = imageops::crop_imm(*img, x0, y0, cw, ch).to_image();
        paste(&mut out, &crop, i as u32 * cw, 0);
    }
    let _ = strip_labels(&mut out, panels, cw, ch);
    out
}

fn strip_labels(
    out: &mut RgbImage,
    panels: &[(&str, &RgbaImage)],
    col: u32,
    y: u32,
) -> Result<(), Box<dyn std::error::Error>> {
    crate::font::sans()?;
    let (w, h) = out.dimensions();
    let root = BitMapBackend::with_buffer(out.as_mut(), (w, h)).into_drawing_area();
    let style = ("sans-serif", 16).into_font().color(&BLACK);
    for (i, (name, _)) in panels.iter().enumerate() {
        let at = ((i as u32 * col + 6) as i32, y as i32 + 3);
        root.draw(&Text::new(name.to_string(), at, style.clone()))?;
    }
    root.present()?;
    Ok(())
}
