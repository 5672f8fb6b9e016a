//! Integration tests for the normal transform: `normal_matrix` must be a
//! positive multiple of the inverse transpose and `transform_normal` must
//! renormalize. The oracle is the math: closed-form inverse transposes for
//! translations, rotations, shears and scales, and, for arbitrary matrices,
//! the defining properties (orthogonal to transformed tangents, outward).

use glam::{DAffine3, DMat3, DQuat, DVec3, Vec3};
use proptest::prelude::*;
use proptest::test_runner::Config;
use shadelab::geometry::uv_sphere;
use shadelab::scene::{normal_matrix, transform_normal};

/// Asserts `m = λ·e` for some λ > 0, to relative precision `tol`.
fn assert_positive_multiple(m: DMat3, e: DMat3, tol: f64, what: &str) {
    let (mv, ev) = (m.to_cols_array(), e.to_cols_array());
    let dot: f64 = mv.iter().zip(&ev).map(|(a, b)| a * b).sum();
    let ee: f64 = ev.iter().map(|b| b * b).sum();
    let lambda = dot / ee;
    assert!(
        lambda > 0.0,
        "{what}: factor {lambda} is not positive\n{m}\nvs\n{e}"
    );
    let err: f64 = mv
        .iter()
        .zip(&ev)
        .map(|(a, b)| (a - lambda * b).powi(2))
        .sum::<f64>()
        .sqrt();
    let norm: f64 = mv.iter().map(|a| a * a).sum::<f64>().sqrt();
    assert!(
        err <= tol * norm,
        "{what}: not proportional (err {err})\n{m}\nvs\n{e}"
    );
}

fn assert_close(a: Vec3, b: DVec3, tol: f64, what: &str) {
    let d = (a.as_dvec3() - b).length();
    assert!(d <= tol, "{what}: {a} vs {b} (|d| = {d})");
}

/// A spread of unit normals, including the axes.
fn sample_normals() -> Vec<Vec3> {
    let mut out = vec![Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z];
    for i in 0..40 {
        // A Fibonacci spiral over the sphere.
        let z = 1.0 - (i as f64 + 0.5) / 20.0;
        let phi = i as f64 * 2.399_963_229_728_653;
        let r = (1.0 - z * z).sqrt();
        out.push(
            DVec3::new(r * phi.cos(), r * phi.sin(), z)
                .normalize()
                .as_vec3(),
        );
    }
    out
}

#[test]
fn translation_leaves_normals_alone() {
    for t in [DVec3::new(3.0, -2.0, 7.5), DVec3::new(1e6, 0.0, -1e-3)] {
        let model = DAffine3::from_translation(t);
        let nm = normal_matrix(model.matrix3).unwrap();
        assert_positive_multiple(nm, DMat3::IDENTITY, 1e-15, "translation");
        for n in sample_normals() {
            assert_close(
                transform_normal(&nm, n),
                n.as_dvec3().normalize(),
                1e-6,
                "translation",
            );
        }
    }
}

#[test]
fn rotation_rotates_normals_like_vectors() {
    let rotations = [
        DQuat::from_rotation_x(0.3),
        DQuat::from_rotation_y(-2.0),
        DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2),
        DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 1.234),
    ];
    for q in rotations {
        let r = DMat3::from_quat(q);
        // With a translation too: it must not matter.
        let model = DAffine3::from_rotation_translation(q, DVec3::new(-4.0, 5.0, 6.0));
        let nm = normal_matrix(model.matrix3).unwrap();
        assert_positive_multiple(nm, r, 1e-12, "rotation");
        for n in sample_normals() {
            assert_close(transform_normal(&nm, n), r * n.as_dvec3(), 1e-6, "rotation");
        }
    }
    // A quarter turn about z takes +x to +y.
    let nm = normal_matrix(DMat3::from_rotation_z(std::f64::consts::FRAC_PI_2)).unwrap();
    assert_close(
        transform_normal(&nm, Vec3::X),
        DVec3::Y,
        1e-7,
        "quarter turn",
    );
}

#[test]
fn x_shear_gives_negative_y_shear_of_normals() {
    for k in [0.5, 2.0, -1.5] {
        // x' = x + k·y: the y column of A is (k, 1, 0).
        let a = DMat3::from_cols(DVec3::X, DVec3::new(k, 1.0, 0.0), DVec3::Z);
        assert_eq!(a * DVec3::new(0.0, 1.0, 0.0), DVec3::new(k, 1.0, 0.0));
        let nm = normal_matrix(a).unwrap();
        // A⁻ᵀ maps n to (nx, ny − k·nx, nz).
        let expected = DMat3::from_cols(DVec3::new(1.0, -k, 0.0), DVec3::Y, DVec3::Z);
        assert_positive_multiple(nm, expected, 1e-15, "x shear");
        for n in sample_normals() {
            let want = DVec3::new(n.x as f64, n.y as f64 - k * n.x as f64, n.z as f64).normalize();
            assert_close(transform_normal(&nm, n), want, 1e-6, "x shear");
        }
        // The plane y = 0 (normal +y) is sheared into itself: normal stays +y.
        assert_close(
            transform_normal(&nm, Vec3::Y),
            DVec3::Y,
            1e-7,
            "x shear of +y",
        );
        // The plane x = 0 (normal +x) becomes the plane x = k·y.
        let n = transform_normal(&nm, Vec3::X).as_dvec3();
        assert!(n.dot(a * DVec3::Y).abs() < 1e-7 && n.dot(a * DVec3::Z).abs() < 1e-7);
    }
}

#[test]
fn y_shear_gives_negative_x_shear_of_normals() {
    for k in [0.5, 3.0, -0.25] {
        // y' = y + k·x: the x column of A is (1, k, 0).
        let a = DMat3::from_cols(DVec3::new(1.0, k, 0.0), DVec3::Y, DVec3::Z);
        let nm = normal_matrix(a).unwrap();
        // A⁻ᵀ maps n to (nx − k·ny, ny, nz).
        let expected = DMat3::from_cols(DVec3::X, DVec3::new(-k, 1.0, 0.0), DVec3::Z);
        assert_positive_multiple(nm, expected, 1e-15, "y shear");
        for n in sample_normals() {
            let want = DVec3::new(n.x as f64 - k * n.y as f64, n.y as f64, n.z as f64).normalize();
            assert_close(transform_normal(&nm, n), want, 1e-6, "y shear");
        }
    }
}

#[test]
fn scaling_divides_normals_by_the_scale() {
    for s in [
        DVec3::new(2.0, 3.0, 4.0),
        DVec3::new(0.1, 10.0, 1.0),
        DVec3::new(1e-3, 1.0, 1e3),
        DVec3::new(-2.0, 1.0, 0.5),   // mirrored
        DVec3::new(-1.0, -1.0, -1.0), // point reflection
    ] {
        let a = DMat3::from_diagonal(s);
        let nm = normal_matrix(a).unwrap();
        assert_positive_multiple(nm, DMat3::from_diagonal(1.0 / s), 1e-15, "scale");
        for n in sample_normals() {
            let want = (n.as_dvec3() / s).normalize();
            assert_close(transform_normal(&nm, n), want, 1e-6, &format!("scale {s}"));
        }
    }
    // Uniform scale does not change directions at all.
    let nm = normal_matrix(DMat3::from_diagonal(DVec3::splat(5.0))).unwrap();
    for n in sample_normals() {
        assert_close(
            transform_normal(&nm, n),
            n.as_dvec3(),
            1e-6,
            "uniform scale",
        );
    }
}

#[test]
fn mirror_keeps_outward_normals_outward() {
    for a in [
        DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0)),
        DMat3::from_diagonal(DVec3::new(1.0, -2.0, 0.5)),
        DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0)) * DMat3::from_rotation_y(0.7),
    ] {
        assert!(a.determinant() < 0.0);
        let nm = normal_matrix(a).unwrap();
        assert_positive_multiple(nm, a.inverse().transpose(), 1e-12, "mirror");
        for p in sample_normals() {
            let n = transform_normal(&nm, p).as_dvec3();
            assert!(
                n.dot(a * p.as_dvec3()) > 0.0,
                "mirror {a}: normal at {p} turned inward"
            );
        }
    }
    // diag(-1, 1, 1) maps the outward normal +x at (1, 0, 0) to -x at (-1, 0, 0).
    let nm = normal_matrix(DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0))).unwrap();
    assert_close(
        transform_normal(&nm, Vec3::X),
        -DVec3::X,
        1e-7,
        "mirror of +x",
    );
    assert_close(
        transform_normal(&nm, Vec3::Y),
        DVec3::Y,
        1e-7,
        "mirror of +y",
    );
}

/// The mesh-level use of the normal transform: a mirrored sphere's vertex
/// normals still point away from its centre.
#[test]
fn mirrored_mesh_keeps_normals_outward() {
    let mesh = uv_sphere(12, 6).unwrap();
    let m = glam::DMat4::from_cols(
        glam::DVec4::new(-2.0, 0.0, 0.0, 0.0),
        glam::DVec4::new(0.3, 1.0, 0.0, 0.0),
        glam::DVec4::new(0.0, 0.0, 0.5, 0.0),
        glam::DVec4::new(1.0, 2.0, 3.0, 1.0),
    );
    let t = mesh.transformed(m).unwrap();
    let centre = DVec3::new(1.0, 2.0, 3.0);
    for (p, n) in t.positions().iter().zip(t.normals()) {
        assert!((n.length() - 1.0).abs() < 1e-6);
        assert!(
            n.as_dvec3().dot(p.as_dvec3() - centre) > 0.0,
            "normal {n} at {p} points inward"
        );
    }
}

#[test]
fn singular_matrices_have_no_normal_matrix() {
    let singular = [
        DMat3::ZERO,
        DMat3::from_diagonal(DVec3::new(1.0, 0.0, 1.0)),
        DMat3::from_diagonal(DVec3::new(0.0, 0.0, 0.0)),
        // Rank 2 with an exactly representable dependency: c2 = 2·c1 − c0.
        DMat3::from_cols(
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(4.0, 5.0, 6.0),
            DVec3::new(7.0, 8.0, 9.0),
        ),
        // Rank 1.
        DMat3::from_cols(
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(2.0, 4.0, 6.0),
            DVec3::new(-1.0, -2.0, -3.0),
        ),
        // A projection onto the xy plane.
        DMat3::from_cols(DVec3::X, DVec3::Y, DVec3::new(0.5, 0.5, 0.0)),
    ];
    for a in singular {
        assert!(
            normal_matrix(a).is_err(),
            "singular {a} gave a normal matrix"
        );
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let a = DMat3::from_cols(DVec3::new(bad, 0.0, 0.0), DVec3::Y, DVec3::Z);
        assert!(
            normal_matrix(a).is_err(),
            "non-finite {a} gave a normal matrix"
        );
    }
}

/// A rank-2 matrix whose dependency is not exactly representable has a
/// determinant of about 1e-17 instead of 0, and `normal_matrix` accepts it
/// (its `det == 0.0` test is not scale-aware), returning a rank-1 matrix
/// that sends every normal to the same line. Conversely a well-conditioned
/// uniform scale of 1e-110 is rejected because its determinant underflows.
#[test]
fn numerically_singular_and_tiny_scale_matrices() {
    let (a, b) = (DVec3::new(0.1, 0.7, 1.3), DVec3::new(-0.3, 0.2, 0.9));
    let rank2 = DMat3::from_cols(a, b, a * 0.1 + b * 0.3);
    assert!(
        normal_matrix(rank2).is_err(),
        "rank-2 matrix (det {:e}) accepted",
        rank2.determinant()
    );
    let tiny = DMat3::from_diagonal(DVec3::splat(1e-110));
    assert!(
        normal_matrix(tiny).is_ok(),
        "invertible uniform scale 1e-110 rejected"
    );
}

#[test]
fn zero_normal_transforms_to_a_finite_unit_vector() {
    for a in [
        DMat3::IDENTITY,
        DMat3::from_diagonal(DVec3::new(2.0, -3.0, 0.5)),
    ] {
        let nm = normal_matrix(a).unwrap();
        let n = transform_normal(&nm, Vec3::ZERO);
        assert!(n.is_finite(), "{n}");
        assert!((n.length() - 1.0).abs() < 1e-6, "{n}");
    }
}

fn entry() -> impl Strategy<Value = f64> {
    -3.0..3.0f64
}

fn matrix() -> impl Strategy<Value = DMat3> {
    prop::array::uniform9(entry())
        .prop_map(|e| DMat3::from_cols_array(&e))
        .prop_filter("near-singular", |a| a.determinant().abs() > 1e-3)
}

fn unit_vector() -> impl Strategy<Value = DVec3> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
        .prop_map(|(x, y, z)| DVec3::new(x, y, z))
        .prop_filter("short", |v| v.length() > 0.1)
        .prop_map(|v| v.normalize())
}

proptest! {
    #![proptest_config(Config { cases: 256, failure_persistence: None, ..Config::default() })]

    /// For any invertible A, the transformed normal is unit and orthogonal
    /// to every transformed tangent A·u (u ⟂ n), measured as the cosine of
    /// the angle between them.
    #[test]
    fn transformed_normal_is_unit_and_orthogonal_to_transformed_tangents(
        a in matrix(),
        n in unit_vector(),
        r1 in unit_vector(),
        r2 in unit_vector(),
    ) {
        let n32 = n.as_vec3();
        let n = n32.as_dvec3();
        let nm = normal_matrix(a).unwrap();
        let out = transform_normal(&nm, n32);
        prop_assert!(out.is_finite());
        prop_assert!((out.as_dvec3().length() - 1.0).abs() < 1e-6, "length {}", out.length());
        // Tangents: random vectors with their n component removed.
        for r in [r1, r2, n.cross(r1)] {
            let u = r - r.dot(n) / n.dot(n) * n;
            prop_assume!(u.length() > 1e-3);
            let au = a * u;
            let cos = out.as_dvec3().dot(au) / au.length();
            prop_assert!(cos.abs() < 1e-6, "cos(angle to A·u) = {} for A = {}, n = {}, u = {}", cos, a, n, u);
        }
        // And it agrees with the inverse transpose (positive factor).
        let want = (a.inverse().transpose() * n).normalize();
        prop_assert!((out.as_dvec3() - want).length() < 1e-5, "{} vs {}", out, want);
    }

    /// Outward stays outward, for mirrors (det < 0) as well: at a point p of
    /// the unit sphere (outward normal p), the transformed normal points
    /// along A·p, i.e. away from the ellipsoid's centre.
    #[test]
    fn outward_normals_stay_outward(a in matrix(), p in unit_vector(), mirror in any::<bool>()) {
        // Flip a column to get the det < 0 half as often as the det > 0 one.
        let a = if mirror == (a.determinant() > 0.0) {
            DMat3::from_cols(-a.x_axis, a.y_axis, a.z_axis)
        } else {
            a
        };
        prop_assert_eq!(a.determinant() < 0.0, mirror);
        let nm = normal_matrix(a).unwrap();
        let p32 = p.as_vec3();
        let n = transform_normal(&nm, p32).as_dvec3();
        let ap = a * p32.as_dvec3();
        prop_assert!(n.dot(ap) > 0.0, "A = {} (det {}), p = {}: n' = {}, A·p = {}", a, a.determinant(), p, n, ap);
        // Exactly: n'·A·p = |p|² / |A⁻ᵀ p|.
        let exact = p32.as_dvec3().length_squared() / (a.inverse().transpose() * p32.as_dvec3()).length();
        prop_assert!((n.dot(ap) - exact).abs() < 1e-5 * ap.length().max(1.0), "{} vs {}", n.dot(ap), exact);
    }

    /// sign(det)·cof(A) is |det A|·A⁻ᵀ exactly (a positive factor).
    #[test]
    fn normal_matrix_is_a_positive_multiple_of_the_inverse_transpose(a in matrix()) {
        let nm = normal_matrix(a).unwrap();
        let it = a.inverse().transpose();
        // Fix the positive factor from one large entry, then compare all.
        let (k, big) = it.to_cols_array().iter().enumerate().fold((0, 0.0f64), |b, (i, e)| if e.abs() > b.1.abs() { (i, *e) } else { b });
        let factor = nm.to_cols_array()[k] / big;
        prop_assert!(factor > 0.0, "factor {factor}");
        let want = it * factor;
        let err = (nm - want).to_cols_array().iter().map(|e| e.abs()).fold(0.0, f64::max);
        let scale = want.to_cols_array().iter().map(|e| e.abs()).fold(0.0, f64::max);
        prop_assert!(err <= 1e-9 * scale.max(1.0), "{} vs {}", nm, want);
    }
}
