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
    let singular = || {
        Error::value(
            "model transform",
            "the matrix is singular (a zero scale?) or not finite",
        )
    };
    // Scale to entries of magnitude ≤ 1 first: the result is only defined
    // up to a positive factor, and this keeps the determinant and the
    // cofactors away from overflow and underflow at any scale.
    let s = a.to_cols_array().iter().fold(0.0f64, |m, e| m.max(e.abs()));
    if !(s > 0.0 && s.is_finite()) {
        return Err(singular());
    }
    let a = a * (1.0 / s);
    let (c0, c1, c2) = (a.x_axis, a.y_axis, a.z_axis);
    // Columns of cof(A) are the cross products of A's columns.
    let cof = DMat3::from_cols(c1.cross(c2), c2.cross(c0), c0.cross(c1));
    let det = c0.dot(cof.x_axis);
    // Relative singularity test: |det| ≤ |c0|·|c1|·|c2| (Hadamard), so the
    // ratio is the volume of the unit-column parallelepiped; a rank-deficient
    // matrix gives rounding noise, about 1e-16.
    let volume = c0.length() * c1.length() * c2.length();
    if det.is_nan() || det.abs() <= 1e-12 * volume {
        return Err(singular());
    }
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
