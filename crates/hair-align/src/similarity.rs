//! Similarity transforms `x ↦ s·R·x + t` (scale, rotation, translation), their composition and
//! the closed-form least-squares fit of Umeyama (1991) through nalgebra's SVD.

use glam::{DMat3, DQuat, DVec3, Vec3};
use hair_mesh::TriMesh;

/// A similarity transform `x ↦ s·R·x + t` (f64).
///
/// # Units
/// `scale` is dimensionless; `translation` in metres of the target frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Similarity {
    /// Uniform scale `s > 0`.
    pub scale: f64,
    /// Rotation `R` (unit quaternion).
    pub rotation: DQuat,
    /// Translation `t`.
    pub translation: DVec3,
}

impl Default for Similarity {
    fn default() -> Self {
        Similarity::IDENTITY
    }
}

impl Similarity {
    /// The identity.
    pub const IDENTITY: Similarity = Similarity {
        scale: 1.0,
        rotation: DQuat::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// `x ↦ s·R·x + t` from its parts (the rotation is re-normalised).
    pub fn new(scale: f64, rotation: DQuat, translation: DVec3) -> Similarity {
        Similarity {
            scale,
            rotation: rotation.normalize(),
            translation,
        }
    }

    /// Applies the transform to a point (f64).
    pub fn apply_f64(&self, p: DVec3) -> DVec3 {
        self.rotation * p * self.scale + self.translation
    }

    /// Applies the transform to a point.
    pub fn apply(&self, p: Vec3) -> Vec3 {
        self.apply_f64(p.as_dvec3()).as_vec3()
    }

    /// Rotates a direction (no scale, no translation).
    pub fn rotate(&self, d: Vec3) -> Vec3 {
        (self.rotation * d.as_dvec3()).as_vec3()
    }

    /// Applies the transform to a mesh (positions; normals rotated). Attributes are kept.
    pub fn apply_mesh(&self, mesh: &TriMesh) -> TriMesh {
        let mut out = mesh.clone();
        let s = *self;
        out.transform(move |p| s.apply(p), Some(&move |n| s.rotate(n)));
        out
    }

    /// `self ∘ first`: first `first`, then `self`.
    pub fn after(&self, first: &Similarity) -> Similarity {
        Similarity::new(
            self.scale * first.scale,
            self.rotation * first.rotation,
            self.apply_f64(first.translation),
        )
    }

    /// The inverse transform (`scale > 0` assumed; a zero scale gives non-finite values).
    pub fn inverse(&self) -> Similarity {
        let r = self.rotation.inverse();
        let s = 1.0 / self.scale;
        Similarity::new(s, r, -(r * self.translation) * s)
    }

    /// The rotation as a matrix.
    pub fn rotation_matrix(&self) -> DMat3 {
        DMat3::from_quat(self.rotation)
    }

    /// Rotation angle of `R` (radians, in `[0, π]`).
    ///
    /// # Units
    /// Radians.
    pub fn angle(&self) -> f64 {
        self.rotation
            .to_axis_angle()
            .1
            .abs()
            .min(std::f64::consts::TAU)
    }

    /// Least-squares similarity (Umeyama 1991) mapping `src[i]` onto `dst[i]`:
    /// `argmin Σ wᵢ ‖s·R·srcᵢ + t − dstᵢ‖²` with `R ∈ SO(3)` (reflections excluded through the
    /// sign of `det(U Vᵀ)`). With `fixed_scale = Some(s)` the scale is not fitted.
    ///
    /// `None` when fewer than 2 pairs, the lengths differ, or the source points are all equal.
    /// With 2 pairs the rotation about their axis is the smallest one (SVD minimum-norm choice).
    pub fn umeyama(
        src: &[DVec3],
        dst: &[DVec3],
        weights: Option<&[f64]>,
        fixed_scale: Option<f64>,
    ) -> Option<Similarity> {
        if src.len() != dst.len() || src.len() < 2 {
            return None;
        }
        let w = |i: usize| weights.map_or(1.0, |w| w[i]);
        let wsum: f64 = (0..src.len()).map(w).sum();
        if wsum.is_nan() || wsum <= 0.0 {
            return None;
        }
        let mut ms = DVec3::ZERO;
        let mut md = DVec3::ZERO;
        for i in 0..src.len() {
            ms += src[i] * w(i);
            md += dst[i] * w(i);
        }
        ms /= wsum;
        md /= wsum;
        let mut cov = nalgebra::Matrix3::<f64>::zeros();
        let mut var_s = 0.0;
        for i in 0..src.len() {
            let a = src[i] - ms;
            let b = dst[i] - md;
            let (a, b) = (
                nalgebra::Vector3::new(a.x, a.y, a.z),
                nalgebra::Vector3::new(b.x, b.y, b.z),
            );
            cov += b * a.transpose() * w(i);
            var_s += a.norm_squared() * w(i);
        }
        cov /= wsum;
        var_s /= wsum;
        if var_s.is_nan() || var_s <= 0.0 {
            return None;
        }
        let svd = cov.svd(true, true);
        let (u, vt) = (svd.u?, svd.v_t?);
        let mut sdiag = nalgebra::Matrix3::<f64>::identity();
        if (u * vt).determinant() < 0.0 {
            sdiag[(2, 2)] = -1.0;
        }
        let r = u * sdiag * vt;
        let trace_ds: f64 = (0..3).map(|k| svd.singular_values[k] * sdiag[(k, k)]).sum();
        let scale = fixed_scale.unwrap_or(trace_ds / var_s);
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        let m = DMat3::from_cols_array(&[
            r[(0, 0)],
            r[(1, 0)],
            r[(2, 0)],
            r[(0, 1)],
            r[(1, 1)],
            r[(2, 1)],
            r[(0, 2)],
            r[(1, 2)],
            r[(2, 2)],
        ]);
        let rotation = DQuat::from_mat3(&m).normalize();
        let translation = md - rotation * ms * scale;
        Some(Similarity::new(scale, rotation, translation))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn umeyama_inverts_any_similarity(
            ls in -2.0f64..2.0,
            ax in -3.1f64..3.1, ay in -1.5f64..1.5, az in -3.1f64..3.1,
            tx in -100.0f64..100.0, ty in -100.0f64..100.0, tz in -100.0f64..100.0,
        ) {
            let t = Similarity::new(
                ls.exp(),
                DQuat::from_euler(glam::EulerRot::YXZ, ax, ay, az),
                DVec3::new(tx, ty, tz),
            );
            let src: Vec<DVec3> = (0..6)
                .map(|i| DVec3::new((i as f64).cos(), (i as f64 * 1.3).sin(), 0.2 * i as f64))
                .collect();
            let dst: Vec<DVec3> = src.iter().map(|p| t.apply_f64(*p)).collect();
            let fit = Similarity::umeyama(&dst, &src, None, None).expect("fit");
            let id = fit.after(&t);
            prop_assert!((id.scale - 1.0).abs() < 1e-9);
            prop_assert!(id.angle() < 1e-6, "angle {}", id.angle());
            prop_assert!(id.translation.length() < 1e-6 * (1.0 + t.translation.length()));
            let inv = t.inverse().after(&t);
            prop_assert!(inv.angle() < 1e-9 && (inv.scale - 1.0).abs() < 1e-12);
            prop_assert!(inv.translation.length() < 1e-9 * (1.0 + t.translation.length()));
        }
    }

    #[test]
    fn umeyama_recovers_a_similarity_and_inverse_composes_to_identity() {
        let t = Similarity::new(
            1.7,
            DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.2, 0.1),
            DVec3::new(0.5, -1.0, 2.0),
        );
        let src: Vec<DVec3> = (0..10)
            .map(|i| {
                let f = i as f64;
                DVec3::new(f.sin(), (2.0 * f).cos(), 0.1 * f)
            })
            .collect();
        let dst: Vec<DVec3> = src.iter().map(|p| t.apply_f64(*p)).collect();
        let fit = Similarity::umeyama(&src, &dst, None, None).expect("fit");
        assert!((fit.scale - 1.7).abs() < 1e-9, "{}", fit.scale);
        for p in &src {
            assert!((fit.apply_f64(*p) - t.apply_f64(*p)).length() < 1e-9);
            assert!((t.inverse().after(&t).apply_f64(*p) - *p).length() < 1e-9);
        }
        assert!(Similarity::umeyama(&src[..1], &dst[..1], None, None).is_none());
        let same = vec![DVec3::ONE; 4];
        assert!(Similarity::umeyama(&same, &dst[..4], None, None).is_none());
    }
}
