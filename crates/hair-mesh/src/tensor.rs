//! [`Sym3`]: a symmetric 3×3 tensor, the sign-invariant representation of an unoriented direction.
//!
//! A direction `d` (with `d ≡ −d`) is stored as `M = d dᵀ` wherever it is averaged or diffused
//! (Paris et al. 2004; the paper's §"Direction Projection"). Averages of such tensors stay
//! symmetric positive semi-definite; the averaged direction is the principal eigenvector and the
//! eigenvalue spread measures how much the inputs agree.

use glam::Vec3;

/// A symmetric 3×3 matrix stored as its six distinct entries
/// `[xx, yy, zz, xy, xz, yz]` (f32 storage; eigen problems in f64).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sym3(pub [f32; 6]);

impl Sym3 {
    /// The zero tensor (no evidence).
    pub const ZERO: Sym3 = Sym3([0.0; 6]);

    /// `d dᵀ` of a direction (normalised first; a zero vector gives [`Sym3::ZERO`]).
    pub fn from_direction(d: Vec3) -> Sym3 {
        let d = d.normalize_or_zero();
        Sym3([
            d.x * d.x,
            d.y * d.y,
            d.z * d.z,
            d.x * d.y,
            d.x * d.z,
            d.y * d.z,
        ])
    }

    /// `self + w·other`.
    pub fn add_scaled(&self, other: &Sym3, w: f32) -> Sym3 {
        let mut r = self.0;
        for (a, b) in r.iter_mut().zip(other.0) {
            *a += w * b;
        }
        Sym3(r)
    }

    /// `s·self`.
    pub fn scaled(&self, s: f32) -> Sym3 {
        Sym3(self.0.map(|a| a * s))
    }

    /// Trace `xx + yy + zz` (1 for a single `d dᵀ`).
    pub fn trace(&self) -> f32 {
        self.0[0] + self.0[1] + self.0[2]
    }

    /// Squared Frobenius norm `Σ_ij M_ij²` (off-diagonal entries count twice).
    pub fn frobenius_squared(&self) -> f32 {
        let m = &self.0;
        m[0] * m[0] + m[1] * m[1] + m[2] * m[2] + 2.0 * (m[3] * m[3] + m[4] * m[4] + m[5] * m[5])
    }

    /// The tensor divided by its trace (trace 1), or zero when the trace is not positive.
    pub fn normalized_trace(&self) -> Sym3 {
        let t = self.trace();
        if t > 0.0 {
            self.scaled(1.0 / t)
        } else {
            Sym3::ZERO
        }
    }

    /// `M v`.
    pub fn mul_vec(&self, v: Vec3) -> Vec3 {
        let m = &self.0;
        Vec3::new(
            m[0] * v.x + m[3] * v.y + m[4] * v.z,
            m[3] * v.x + m[1] * v.y + m[5] * v.z,
            m[4] * v.x + m[5] * v.y + m[2] * v.z,
        )
    }

    /// Eigen-decomposition in f64: eigenvalues in decreasing order and their unit eigenvectors.
    pub fn eigen(&self) -> ([f64; 3], [Vec3; 3]) {
        let m = self.0.map(f64::from);
        let a = nalgebra::Matrix3::new(m[0], m[3], m[4], m[3], m[1], m[5], m[4], m[5], m[2]);
        let e = nalgebra::SymmetricEigen::new(a);
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&i, &j| e.eigenvalues[j].total_cmp(&e.eigenvalues[i]));
        let vals = idx.map(|i| e.eigenvalues[i]);
        let vecs = idx.map(|i| {
            let c = e.eigenvectors.column(i);
            Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32).normalize_or_zero()
        });
        (vals, vecs)
    }

    /// The principal direction (eigenvector of the largest eigenvalue) with a deterministic sign
    /// (its largest-magnitude component is positive), and the anisotropy confidence
    /// `(λ₁ − λ₂) / (λ₁ + λ₂)` in `[0, 1]` (0 for the zero tensor or an isotropic one).
    pub fn principal(&self) -> (Vec3, f32) {
        let (vals, vecs) = self.eigen();
        let d = canonical_sign(vecs[0]);
        let (l1, l2) = (vals[0].max(0.0), vals[1].max(0.0));
        let conf = if l1 + l2 > 0.0 {
            ((l1 - l2) / (l1 + l2)) as f32
        } else {
            0.0
        };
        (d, conf.clamp(0.0, 1.0))
    }
}

/// Flips `v` so that its largest-magnitude component is positive (a canonical representative of
/// an unoriented direction; used wherever a direction must become a vector deterministically).
pub fn canonical_sign(v: Vec3) -> Vec3 {
    let a = v.abs();
    let c = if a.x >= a.y && a.x >= a.z {
        v.x
    } else if a.y >= a.z {
        v.y
    } else {
        v.z
    };
    if c < 0.0 { -v } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn principal_of_single_direction_is_that_direction() {
        let d = Vec3::new(0.3, -0.8, 0.52).normalize();
        let (p, c) = Sym3::from_direction(d).principal();
        assert!(p.dot(d).abs() > 0.9999);
        assert!(c > 0.999);
        let (q, _) = Sym3::from_direction(-d).principal();
        assert_eq!(p, q, "sign invariance");
    }

    #[test]
    fn average_of_orthogonal_directions_has_low_confidence() {
        let m = Sym3::from_direction(Vec3::X).add_scaled(&Sym3::from_direction(Vec3::Y), 1.0);
        let (_, c) = m.principal();
        assert!(c < 1e-5);
        assert!((m.trace() - 2.0).abs() < 1e-6);
        assert!((m.frobenius_squared() - 2.0).abs() < 1e-6);
    }
}
