//! Model transforms and the normal transform.

use glam::{DMat3, Vec3};

use crate::error::{Error, Result};

/// The largest condition number `‖A‖_F·‖A⁻¹‖_F` of a model matrix's
/// linear part that [`normal_matrix`] accepts: 10¹⁵. It bounds the
/// rounding of the normal transform in `f64` (a normal is turned by at
/// most about `4·2⁻⁵³·κ` radians, 0.04 at 10¹⁴), and admits scales from
/// 10⁻⁶ to 10⁶ on different axes (κ = 10¹²) with a shear or a rotation.
pub const MAX_CONDITION: f64 = 1e15;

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
/// Where the columns of `a` are far from orthogonal (`|det| < 10⁻⁸·|a₀|·|a₁|·|a₂|`,
/// a strong shear, or a scale applied after a rotation that leaves two
/// singular values small), the determinant and the cofactors are
/// differences of nearly equal products, and so is their sign: there
/// `A⁻ᵀ` comes from a QR factorization instead, which keeps the rounding
/// to about `2⁻⁵³·κ` (the condition number) relative. Models built as
/// `translate · rotate · scale` have orthogonal columns and never take
/// that path.
///
/// The factor is a power of two that puts the largest entry in [1, 2), so
/// that the matrix keeps its precision in `f32`, as the renderer uses it:
/// with a condition number of at most [`MAX_CONDITION`], no product of a
/// unit normal with it is below 10⁻¹⁵, whose square is far from `f32`'s
/// subnormals.
///
/// A singular (or non-finite) `a` has no normal transform: that is an
/// error, and so is one whose condition number exceeds [`MAX_CONDITION`].
pub fn normal_matrix(a: DMat3) -> Result<DMat3> {
    let singular = || {
        Error::value(
            "model transform",
            "the matrix is singular or nearly so (a zero scale, or a condition number over 1e15), or not finite",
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
    // |det| ≤ |c0|·|c1|·|c2| (Hadamard); the ratio is the volume of the
    // unit-column parallelepiped, and the relative rounding of det is
    // about 2⁻⁵³ over it.
    let volume = c0.length() * c1.length() * c2.length();
    let (nm, inverse_norm) = if det.abs() >= 1e-8 * volume {
        (cof * det.signum(), fro(cof) / det.abs())
    } else {
        let it = inverse_transpose_qr(a);
        (it, fro(it))
    };
    // Numerically singular: the condition number ‖A‖·‖A⁻¹‖ (Frobenius)
    // beyond MAX_CONDITION, or not finite (a rank-deficient matrix has a
    // determinant of zero or of rounding noise).
    let condition = fro(a) * inverse_norm;
    if condition.is_nan() || condition > MAX_CONDITION {
        return Err(singular());
    }
    // Then by a power of two (exact, so it changes no bit of a normalized
    // result) to a largest entry in [1, 2): the renderer casts the matrix
    // to f32, where a scale of (1e-6, 1e-6, 1e6), whose cofactors are here
    // 1e-12, 1e-12 and 1e-24, would square to below f32's smallest
    // number and lose the normal along the long axis.
    let big = nm
        .to_cols_array()
        .iter()
        .fold(0.0f64, |m, e| m.max(e.abs()));
    Ok(nm * pow2(-exponent(big)))
}

/// The Frobenius norm.
fn fro(m: DMat3) -> f64 {
    m.to_cols_array().iter().map(|e| e * e).sum::<f64>().sqrt()
}

/// `A⁻ᵀ` from `A = Q·R` (Gram–Schmidt with each projection done twice,
/// which keeps `Q` orthogonal to rounding): `A⁻ᵀ = Q·R⁻ᵀ`, with the
/// triangular inverse in closed form. Non-finite for a singular `a`.
fn inverse_transpose_qr(a: DMat3) -> DMat3 {
    let (c0, c1, c2) = (a.x_axis, a.y_axis, a.z_axis);
    let r00 = c0.length();
    let q0 = c0 / r00;
    let (mut v1, mut r01) = (c1, 0.0);
    for _ in 0..2 {
        let p = q0.dot(v1);
        r01 += p;
        v1 -= p * q0;
    }
    let r11 = v1.length();
    let q1 = v1 / r11;
    let (mut v2, mut r02, mut r12) = (c2, 0.0, 0.0);
    for _ in 0..2 {
        let p = q0.dot(v2);
        r02 += p;
        v2 -= p * q0;
        let p = q1.dot(v2);
        r12 += p;
        v2 -= p * q1;
    }
    let r22 = v2.length();
    let q2 = v2 / r22;
    // R⁻¹ of R = [[r00, r01, r02], [0, r11, r12], [0, 0, r22]].
    let (i00, i11, i22) = (1.0 / r00, 1.0 / r11, 1.0 / r22);
    let i01 = -r01 * i00 * i11;
    let i12 = -r12 * i11 * i22;
    let i02 = (r01 * r12 - r02 * r11) * i00 * i11 * i22;
    // Column j of Q·R⁻ᵀ is Σₖ qₖ·(R⁻¹)ⱼₖ.
    DMat3::from_cols(
        q0 * i00 + q1 * i01 + q2 * i02,
        q1 * i11 + q2 * i12,
        q2 * i22,
    )
}

/// The binary exponent `e` of a positive normal `x` (`2^e ≤ x < 2^(e+1)`).
fn exponent(x: f64) -> i32 {
    ((x.to_bits() >> 52) & 0x7ff) as i32 - 1023
}

/// `2^e` for `e` in the normal range (−1022 ..= 1023).
fn pow2(e: i32) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// Transforms a normal with a matrix from [`normal_matrix`] and renormalizes
/// it (in `f64`). A zero input gives `+z`, never NaN.
pub fn transform_normal(nm: &DMat3, n: Vec3) -> Vec3 {
    (*nm * n.as_dvec3())
        .try_normalize()
        .unwrap_or(glam::DVec3::Z)
        .as_vec3()
}
