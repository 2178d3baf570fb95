//! Slope moments of a normal (SPEC section 2) and the texel that carries them.

use glam::{Vec2, Vec3};
use serde::Serialize;

/// One texel of the LEAN pair, in the thesis layout and in linear units (no packing):
/// `lean1 = (n.x, n.y, n.z, m_xy)`, `lean2 = (b.x, b.y, m_xx, m_yy)`.
///
/// At level 0 `b = n.xy / n.z` and `m = (b.x^2, b.y^2, b.x b.y)`; at coarser levels every
/// field is the footprint average, so `n` is the mean normal (not renormalised) and `m - b b^T`
/// the covariance of the slopes under the footprint.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
#[repr(C)]
pub struct LeanTexel {
    pub n: [f32; 3],
    pub m_xy: f32,
    pub b: [f32; 2],
    pub m_xx: f32,
    pub m_yy: f32,
}

impl LeanTexel {
    /// The level-0 texel of a unit normal with `n.z > 0`.
    pub fn from_normal(n: Vec3) -> Self {
        let t = moments_of::<f32>(n);
        Self::from_array(t)
    }

    /// The 8 values in layout order (lean1 then lean2).
    pub fn to_array(&self) -> [f32; 8] {
        [
            self.n[0], self.n[1], self.n[2], self.m_xy, self.b[0], self.b[1], self.m_xx, self.m_yy,
        ]
    }

    /// Inverse of [`LeanTexel::to_array`].
    pub fn from_array(a: [f32; 8]) -> Self {
        Self {
            n: [a[0], a[1], a[2]],
            m_xy: a[3],
            b: [a[4], a[5]],
            m_xx: a[6],
            m_yy: a[7],
        }
    }

    /// Mean slope `B`.
    pub fn b(&self) -> Vec2 {
        Vec2::from(self.b)
    }

    /// Mean normal (the footprint average, shorter than 1 where normals disagree).
    pub fn n(&self) -> Vec3 {
        Vec3::from(self.n)
    }

    /// Covariance of the slopes `(xx, yy, xy)` without base variance, in f64 to avoid the
    /// cancellation `M - B^2` suffers in f32 for large slopes.
    pub fn covariance(&self) -> [f64; 3] {
        let (bx, by) = (self.b[0] as f64, self.b[1] as f64);
        [
            self.m_xx as f64 - bx * bx,
            self.m_yy as f64 - by * by,
            self.m_xy as f64 - bx * by,
        ]
    }
}

/// A float type the MIP filter can accumulate in.
pub trait Real:
    Copy
    + Default
    + Send
    + Sync
    + std::ops::Add<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
{
    fn from_f64(v: f64) -> Self;
    fn from_f32(v: f32) -> Self;
    fn to_f64(self) -> f64;
}

impl Real for f32 {
    #[inline]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline]
    fn from_f32(v: f32) -> Self {
        v
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self as f64
    }
}

impl Real for f64 {
    #[inline]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline]
    fn from_f32(v: f32) -> Self {
        v as f64
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
}

/// Level-0 moments of a normal in precision `T`, layout order.
#[inline]
pub fn moments_of<T: Real>(n: Vec3) -> [T; 8] {
    let (nx, ny, nz) = (T::from_f32(n.x), T::from_f32(n.y), T::from_f32(n.z));
    let bx = nx / nz;
    let by = ny / nz;
    [nx, ny, nz, bx * by, bx, by, bx * bx, by * by]
}
