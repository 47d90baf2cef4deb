//! The ground: a height function `z = h(x, y)` in the world frame.
//!
//! The contact normal is the unit normal of that surface, `(-h_x, -h_y, 1)`
//! normalized, by central differences unless a terrain gives it exactly.

/// A ground-height function. `height` may return `-∞` (no ground there: the
/// foot never touches); NaN and `+∞` are errors the simulator reports.
pub trait Terrain {
    /// Ground height (m, world z) below the world point `(x, y)`.
    fn height(&self, x: f64, y: f64) -> f64;
    /// Height of the world point `p` above the ground below it (m; negative
    /// inside the ground).
    fn clearance(&self, p: [f64; 3]) -> f64 {
        p[2] - self.height(p[0], p[1])
    }
    /// Upward unit normal of the ground at `(x, y)` (world axes).
    fn normal(&self, x: f64, y: f64) -> [f64; 3] {
        let e = 1e-6;
        let hx = (self.height(x + e, y) - self.height(x - e, y)) / (2.0 * e);
        let hy = (self.height(x, y + e) - self.height(x, y - e)) / (2.0 * e);
        if !hx.is_finite() || !hy.is_finite() {
            return [0.0, 0.0, 1.0];
        }
        let n = (hx * hx + hy * hy + 1.0).sqrt();
        [-hx / n, -hy / n, 1.0 / n]
    }
}

/// Level ground at a constant height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flat {
    /// Ground height (m).
    pub height: f64,
}

impl Flat {
    /// Level ground at `z = 0`.
    pub const fn level() -> Self {
        Flat { height: 0.0 }
    }
    /// No ground at all (height `-∞`): free flight forever.
    pub const fn none() -> Self {
        Flat { height: f64::NEG_INFINITY }
    }
}

impl Default for Flat {
    fn default() -> Self {
        Flat::level()
    }
}

impl Terrain for Flat {
    fn height(&self, _x: f64, _y: f64) -> f64 {
        self.height
    }
    fn normal(&self, _x: f64, _y: f64) -> [f64; 3] {
        [0.0, 0.0, 1.0]
    }
}

/// Any `Fn(x, y) -> z` is a terrain.
impl<F: Fn(f64, f64) -> f64> Terrain for F {
    fn height(&self, x: f64, y: f64) -> f64 {
        self(x, y)
    }
}

/// A regular grid of heights with bilinear interpolation; outside the grid the
/// nearest edge value holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Heightfield {
    /// World x of the first column (m).
    pub x0: f64,
    /// World y of the first row (m).
    pub y0: f64,
    /// Grid spacing (m).
    pub spacing: f64,
    /// Number of columns (along x).
    pub nx: usize,
    /// Heights by rows: `heights[iy * nx + ix]` (m).
    pub heights: Vec<f64>,
}

impl Heightfield {
    /// A heightfield; `None` if the sizes do not match or the spacing is not positive.
    pub fn new(x0: f64, y0: f64, spacing: f64, nx: usize, heights: Vec<f64>) -> Option<Self> {
        if nx == 0 || heights.is_empty() || heights.len() % nx != 0 || !(spacing > 0.0) {
            return None;
        }
        Some(Heightfield { x0, y0, spacing, nx, heights })
    }
    fn at(&self, ix: usize, iy: usize) -> f64 {
        let ny = self.heights.len() / self.nx;
        let (ix, iy) = (ix.min(self.nx - 1), iy.min(ny - 1));
        self.heights.get(iy * self.nx + ix).copied().unwrap_or(f64::NAN)
    }
}

impl Terrain for Heightfield {
    fn height(&self, x: f64, y: f64) -> f64 {
        let ny = self.heights.len() / self.nx;
        let fx = ((x - self.x0) / self.spacing).clamp(0.0, (self.nx - 1) as f64);
        let fy = ((y - self.y0) / self.spacing).clamp(0.0, (ny - 1) as f64);
        if !fx.is_finite() || !fy.is_finite() {
            return f64::NAN;
        }
        let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
        let (tx, ty) = (fx - ix as f64, fy - iy as f64);
        let h00 = self.at(ix, iy);
        let h10 = self.at(ix + 1, iy);
        let h01 = self.at(ix, iy + 1);
        let h11 = self.at(ix + 1, iy + 1);
        (1.0 - ty) * ((1.0 - tx) * h00 + tx * h10) + ty * ((1.0 - tx) * h01 + tx * h11)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_closure_and_heightfield() {
        assert_eq!(Flat::level().height(3.0, 4.0), 0.0);
        let slope = |x: f64, _y: f64| 0.5 * x;
        let n = slope.normal(1.0, 0.0);
        assert!((n[0] + 0.5 / 1.25f64.sqrt()).abs() < 1e-8 && (n[2] - 1.0 / 1.25f64.sqrt()).abs() < 1e-8);
        let hf = Heightfield::new(0.0, 0.0, 1.0, 2, vec![0.0, 1.0, 2.0, 3.0]).unwrap();
        assert!((hf.height(0.5, 0.5) - 1.5).abs() < 1e-12);
        assert_eq!(hf.height(-5.0, -5.0), 0.0);
    }
}
