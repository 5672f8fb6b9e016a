//! Model transforms and the normal transform.

use glam::{DMat3, Vec3};

use crate::error::{Error, Result};

/// The matrix that maps object-space normals to world-space normals for a
/// model matrix whose upper-left 3x3 is `a`: the inverse transpose `A⁻ᵀ`,
/// up to a positive factor.
///
/// It is computed as `sign(det A) · cof(A)`, the cofactor matrix (the
/// transpose of the adjugate), since `cof(A) = det(A)·A⁻ᵀ`: no division,
/// exact for integer matrices, and, with the sign, normals stay outward
/// under a mirroring transform (det < 0), where the bare cofactor would turn
/// them inward. Renormalize after applying it ([`transform_normal`]).
///
/// A singular (or non-finite) `a` has no normal transform: that is an error.
pub fn normal_matrix(a: DMat3) -> Result<DMat3> {
    let det = a.determinant();
    if !det.is_finite() || det == 0.0 {
        return Err(Error::value(
            "model transform",
            "the matrix is singular (a zero scale?) or not finite",
        ));
    }
    let (c0, c1, c2) = (a.x_axis, a.y_axis, a.z_axis);
    // Columns of cof(A) are the cross products of A's columns.
    let cof = DMat3::from_cols(c1.cross(c2), c2.cross(c0), c0.cross(c1));
    Ok(cof * det.signum())
}

/// Transforms a normal with a matrix from [`normal_matrix`] and renormalizes
/// it (in `f64`). A zero input gives `+z`, never NaN.
pub fn transform_normal(nm: &DMat3, n: Vec3) -> Vec3 {
    (*nm * n.as_dvec3())
        .try_normalize()
        .unwrap_or(glam::DVec3::Z)
        .as_vec3()
}
