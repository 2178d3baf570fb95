//! The decoded normals of a map, held as vectors or as the image they are decoded from.

use std::borrow::Cow;

use glam::Vec3;
use rayon::prelude::*;

use super::sampler::Sampler;
use crate::error::{Error, Result};
use crate::input::RawImage;

/// A map of unit normals, row-major, top row first.
///
/// Held either as vectors, or as the decoded image itself with the normals computed from its
/// samples whenever a row is read ([`crate::pass::decode`]). The bake takes the
/// second form: a 4096^2 map then costs its 48 MiB of 8-bit samples instead of 192 MiB of
/// `Vec3`s, and decoding a row again is cheaper than first-touching and re-reading that memory.
#[derive(Debug, Clone)]
pub struct NormalMap {
    width: u32,
    height: u32,
    store: Store,
    /// Largest `|n.x / n.z|` or `|n.y / n.z|`: what the storage formats' range checks read.
    max_abs_slope: f32,
}

#[derive(Debug, Clone)]
enum Store {
    Vectors(Vec<Vec3>),
    Image(Box<(RawImage, Sampler)>),
}

impl PartialEq for NormalMap {
    fn eq(&self, o: &Self) -> bool {
        self.width == o.width && self.height == o.height && *self.data() == *o.data()
    }
}

impl NormalMap {
    /// Build from unit normals (not checked: callers that build maps by hand own that).
    pub fn new(width: u32, height: u32, data: Vec<Vec3>) -> Result<Self> {
        if width == 0 || height == 0 || data.len() != width as usize * height as usize {
            return Err(Error::Parameter(format!(
                "normal map of {width}x{height} needs {} texels, got {}",
                width as u64 * height as u64,
                data.len()
            )));
        }
        Ok(Self::of_vectors(width, height, data))
    }

    pub(super) fn of_vectors(width: u32, height: u32, data: Vec<Vec3>) -> Self {
        let max_abs_slope = data
            .par_iter()
            .map(|&n| abs_slope(n))
            .reduce(|| 0.0f32, f32::max);
        Self {
            width,
            height,
            store: Store::Vectors(data),
            max_abs_slope,
        }
    }

    /// Build by evaluating `f(x, y)` per texel; the result is normalised.
    pub fn from_fn(width: u32, height: u32, f: impl Fn(u32, u32) -> Vec3) -> Self {
        let data = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y).normalize())
            .collect();
        Self::of_vectors(width, height, data)
    }

    pub fn width(&self) -> u32 {
        self.width
    }
    pub fn height(&self) -> u32 {
        self.height
    }

    /// All normals, row-major (decoded into a new vector when held as an image).
    pub fn data(&self) -> Cow<'_, [Vec3]> {
        match &self.store {
            Store::Vectors(v) => Cow::Borrowed(v),
            Store::Image(_) => {
                let w = self.width as usize;
                let mut out = vec![Vec3::Z; w * self.height as usize];
                out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
                    let mut buf = Vec::new();
                    row.copy_from_slice(self.row(y as u32, &mut buf));
                });
                Cow::Owned(out)
            }
        }
    }

    /// Row `y`: borrowed when the map holds vectors, else decoded into `buf`.
    pub fn row<'a>(&'a self, y: u32, buf: &'a mut Vec<Vec3>) -> &'a [Vec3] {
        let w = self.width as usize;
        let y = y as usize;
        match &self.store {
            Store::Vectors(v) => &v[y * w..(y + 1) * w],
            Store::Image(img) => {
                let (raw, sampler) = &**img;
                buf.resize(w, Vec3::Z);
                sampler.decode_texels(raw, y * w..(y + 1) * w, buf);
                buf
            }
        }
    }

    /// Normal at (x, y).
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        let i = y as usize * self.width as usize + x as usize;
        match &self.store {
            Store::Vectors(v) => v[i],
            Store::Image(img) => {
                let (raw, sampler) = &**img;
                let mut out = [Vec3::Z];
                sampler.decode_texels(raw, i..i + 1, &mut out);
                out[0]
            }
        }
    }

    /// A map that decodes `raw` on demand, with its largest slope already measured.
    pub(crate) fn from_image(raw: RawImage, sampler: Sampler, max_abs_slope: f32) -> Self {
        Self {
            width: raw.width,
            height: raw.height,
            store: Store::Image(Box::new((raw, sampler))),
            max_abs_slope,
        }
    }

    /// Largest `|n.x / n.z|` or `|n.y / n.z|` over the map (the largest slope component).
    pub fn max_abs_slope(&self) -> f32 {
        self.max_abs_slope
    }

    /// The image the normals are decoded from, when the map holds one
    /// ([`crate::pass::decode`]).
    pub fn source(&self) -> Option<&RawImage> {
        match &self.store {
            Store::Vectors(_) => None,
            Store::Image(img) => Some(&img.0),
        }
    }
}

/// The slope component of largest magnitude (f32, as the range checks compare it).
#[inline]
fn abs_slope(n: Vec3) -> f32 {
    (n.x / n.z).abs().max((n.y / n.z).abs())
}
