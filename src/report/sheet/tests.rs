//! Tests of the sheet: sizes, copies, colour maps, text, downscaling,
//! errors, determinism, and a demo page.

use super::*;
use crate::report::canvas::BG;
use crate::shade::encode_srgb8_exact;

/// A `w`×`h` opaque image whose pixel (x, y) is `f(x, y)`.
fn image(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> Image {
    let mut data = Vec::with_capacity(w as usize * h as usize * 4);
    for y in 0..h {
        for x in 0..w {
            let c = f(x, y);
            data.extend_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }
    Image::from_rgba(w, h, data).expect("size matches")
}

fn map(w: u32, h: u32, level: f32) -> ErrorMap {
    ErrorMap {
        width: w,
        height: h,
        levels: vec![level; w as usize * h as usize],
    }
}

fn column(title: &str, image: Image, error: Option<ErrorMap>) -> Column {
    Column {
        title: title.into(),
        subtitle: vec!["128 triangles".into()],
        image,
        error,
        figures: vec![
            ("RMSE".into(), "3.21".into()),
            ("max error".into(), "87".into()),
        ],
        note: Some("ground truth".into()),
    }
}

/// Three 64×64 columns: a gradient reference, a zero-error and a
/// saturated-error mode.
fn small_sheet() -> Sheet {
    let grad = |x: u32, y: u32| [(x * 4) as u8, (y * 4) as u8, 100];
    Sheet {
        title: "shadelab compare: test".into(),
        notes: vec!["a footer note".into()],
        columns: vec![
            column("exact", image(64, 64, grad), None),
            column(
                "phong",
                image(64, 64, |_, _| [200, 30, 40]),
                Some(map(64, 64, 0.0)),
            ),
            column("flat", image(64, 64, grad), Some(map(64, 64, 16.0))),
        ],
        error_scale: 16.0,
        inset: None,
    }
}

fn px(img: &Image, x: u32, y: u32) -> [u8; 3] {
    let p = img.pixel(x, y);
    [p[0], p[1], p[2]]
}

fn layout_of(sheet: &Sheet) -> Layout {
    let (w, h) = validate(sheet).expect("valid");
    layout(sheet, &Fonts::load().expect("fonts"), w, h).expect("layout")
}

#[test]
fn small_sheet_has_the_documented_size() {
    let sheet = small_sheet();
    let out = draw(&sheet).expect("draws");
    // Three 224 px columns (64 px renders are narrower than the minimum).
    let width = 2 * MARGIN + 3 * COL_MIN_W + 2 * COL_GAP + LEGEND_GAP + LEGEND_W;
    // One line each of title, subtitle, note and footer; two figures.
    let heat_top =
        MARGIN + TITLE_LH + TITLE_GAP + NAME_LH + SUB_LH + GAP_S + 64 + GAP_L + BODY_LH + LABEL_GAP;
    let columns_end = heat_top + 64 + GAP_M + 2 * BODY_LH + GAP_S + BODY_LH;
    let legend_end = heat_top + BAR_MIN_H + BODY_LH / 2;
    let height = columns_end.max(legend_end) + FOOTER_GAP + 1 + FOOTER_RULE_GAP + BODY_LH + MARGIN;
    assert_eq!((out.width(), out.height()), (width, height));
    assert_eq!(width, 942);
}

#[test]
fn renders_are_copied_one_to_one() {
    let sheet = small_sheet();
    let out = draw(&sheet).expect("draws");
    let lay = layout_of(&sheet);
    for (i, col) in sheet.columns.iter().enumerate() {
        let x = column_x(&lay, i);
        assert_eq!(
            px(&out, x + 32, lay.render_top + 32),
            px(&col.image, 32, 32),
            "column {i}"
        );
        // Corners too: the frame sits outside the render.
        assert_eq!(px(&out, x, lay.render_top), px(&col.image, 0, 0));
        assert_eq!(
            px(&out, x + 63, lay.render_top + 63),
            px(&col.image, 63, 63)
        );
        assert_eq!(px(&out, x - 1, lay.render_top), FRAME);
    }
}

#[test]
fn heat_maps_use_the_colour_map() {
    let sheet = small_sheet();
    let out = draw(&sheet).expect("draws");
    let lay = layout_of(&sheet);
    let centre = |i| px(&out, column_x(&lay, i) + 32, lay.heat_top + 32);
    assert_eq!(centre(1), colormap(0.0));
    assert_eq!(centre(2), colormap(1.0));
    // The reference column shows the placeholder, not a colour map.
    let corner = px(&out, column_x(&lay, 0) + 1, lay.heat_top + 1);
    assert_eq!(corner, PLACEHOLDER);
}

#[test]
fn text_is_drawn() {
    let sheet = small_sheet();
    let out = draw(&sheet).expect("draws");
    let lay = layout_of(&sheet);
    let inked = |x0: u32, y0: u32, w: u32, h: u32| {
        (y0..y0 + h)
            .flat_map(|y| (x0..x0 + w).map(move |x| (x, y)))
            .filter(|&(x, y)| px(&out, x, y) != BG)
            .count()
    };
    // Title, first column name, and footer all have ink.
    assert!(inked(MARGIN, MARGIN, 200, TITLE_LH) > 100);
    assert!(inked(MARGIN, lay.header_top, 100, NAME_LH) > 50);
    assert!(inked(MARGIN, lay.footer_top, 100, BODY_LH) > 30);
    // And the page margin stays blank.
    assert_eq!(inked(0, 0, out.width(), MARGIN - 2), 0);
}

#[test]
fn large_renders_are_downscaled_in_linear_light() {
    // Every third pixel column white: each 3×3 block is 1/3 white.
    let stripes = image(
        1024,
        1024,
        |x, _| if x % 3 == 0 { [255; 3] } else { [0; 3] },
    );
    let sheet = Sheet {
        title: "big".into(),
        notes: vec![],
        columns: vec![column("exact", stripes, None)],
        error_scale: 10.0,
        inset: Some(Inset {
            x: 100,
            y: 100,
            size: 32,
        }),
    };
    assert_eq!(downscale_factor(1024, 1024), 3);
    let lay = layout_of(&sheet);
    assert_eq!((lay.factor, lay.shown_w, lay.shown_h), (3, 342, 342));
    let out = draw(&sheet).expect("draws");
    assert_eq!(
        out.width(),
        2 * MARGIN + 342 + LEGEND_GAP + LEGEND_W,
        "a 342 px render sets the column width"
    );
    // Linear 1/3 is sRGB 156; averaging sRGB codes would give 85.
    let c = px(&out, MARGIN + 171, lay.render_top + 171);
    assert!(c.iter().all(|&v| v.abs_diff(156) <= 1), "{c:?}");
    // The downscale is explained in the footer.
    assert!(lay.footer_lines.join(" ").contains("downscaled 1/3"));
    // The highlight is 32 px magnified ×10 into the 342 px panel, and
    // shows full-resolution stripes: 10 white, 20 black, ...
    let inset = lay.inset.expect("inset");
    assert_eq!(inset.display, 320);
    let row = inset.top + 5;
    assert_eq!(px(&out, MARGIN + 2 * 10 + 5, row), [255; 3]); // x = 102
    assert_eq!(px(&out, MARGIN + 3 * 10 + 5, row), [0; 3]); // x = 103
}

#[test]
fn factor_rule() {
    assert_eq!(downscale_factor(384, 384), 1);
    assert_eq!(downscale_factor(385, 10), 2);
    assert_eq!(downscale_factor(768, 768), 2);
    assert_eq!(downscale_factor(769, 769), 3);
    assert_eq!(downscale_factor(100, 1000), 2);
    assert_eq!(downscale_factor(u32::MAX, 1), u32::MAX.div_ceil(384));
}

#[test]
fn bad_sheets_are_errors() {
    let mut s = small_sheet();
    s.columns.clear();
    assert!(matches!(draw(&s), Err(Error::Value { .. })));

    let mut s = small_sheet();
    s.columns[1].image = image(64, 63, |_, _| [0; 3]);
    assert!(matches!(draw(&s), Err(Error::Value { .. })));

    let mut s = small_sheet();
    s.columns[2].error = Some(map(64, 63, 1.0));
    assert!(draw(&s).is_err());

    let mut s = small_sheet();
    s.columns[2].error = Some(ErrorMap {
        width: 64,
        height: 64,
        levels: vec![0.0; 5],
    });
    assert!(draw(&s).is_err());

    for scale in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let mut s = small_sheet();
        s.error_scale = scale;
        assert!(draw(&s).is_err(), "{scale}");
    }

    for inset in [
        Inset {
            x: 0,
            y: 0,
            size: 0,
        },
        Inset {
            x: 60,
            y: 0,
            size: 8,
        },
        Inset {
            x: 0,
            y: u32::MAX,
            size: u32::MAX,
        },
    ] {
        let mut s = small_sheet();
        s.inset = Some(inset);
        assert!(draw(&s).is_err(), "{inset:?}");
    }

    let mut s = small_sheet();
    for c in &mut s.columns {
        c.image = Image::new(0, 0);
        c.error = None;
    }
    assert!(matches!(draw(&s), Err(Error::ImageSize { .. })));

    let mut s = small_sheet();
    let col = s.columns[0].clone();
    s.columns = vec![col; 100];
    assert!(draw(&s).is_err(), "too wide");
}

#[test]
fn odd_inputs_still_draw() {
    // Non-finite levels, empty strings, an inset as large as the image,
    // awkward sizes, transparent pixels, long texts.
    let mut s = small_sheet();
    s.title = String::new();
    s.notes = vec![String::new(), "word ".repeat(300)];
    s.columns[2].error = Some(ErrorMap {
        width: 64,
        height: 64,
        levels: (0..64 * 64)
            .map(|i| [f32::NAN, f32::INFINITY, -5.0, 1e30][i % 4])
            .collect(),
    });
    s.columns[1].title = "a-very-long-mode-name-that-cannot-fit".repeat(3);
    s.columns[1].figures.push((
        "a very long label for a figure".into(),
        "and a long value too".into(),
    ));
    s.columns[0].image = Image::new(64, 64);
    s.inset = Some(Inset {
        x: 0,
        y: 0,
        size: 64,
    });
    assert!(draw(&s).is_ok());

    let tall = image(3, 2000, |_, y| [(y % 256) as u8; 3]);
    let s = Sheet {
        title: "tall".into(),
        notes: vec![],
        columns: vec![column("x", tall, Some(map(3, 2000, 2.0)))],
        error_scale: 4.0,
        inset: Some(Inset {
            x: 1,
            y: 1990,
            size: 2,
        }),
    };
    let out = draw(&s).expect("draws");
    assert!(out.height() < 2000, "the 2000 px tall render is downscaled");
}

#[test]
fn drawing_is_deterministic() {
    let s = small_sheet();
    assert_eq!(draw(&s).expect("draws"), draw(&s).expect("draws"));
}

/// A synthetic sphere: Lambert plus Blinn-Phong highlight, with the
/// normal computed by `normal` from the exact one (to fake the modes).
fn fake_sphere(size: u32, normal: impl Fn([f32; 3]) -> [f32; 3]) -> Image {
    let light = {
        let l = [-0.4f32, 0.5, 0.77];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        [l[0] / n, l[1] / n, l[2] / n]
    };
    let half = {
        let h = [light[0], light[1], light[2] + 1.0];
        let n = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
        [h[0] / n, h[1] / n, h[2] / n]
    };
    let r = size as f32 * 0.42;
    let c = size as f32 / 2.0;
    image(size, size, |x, y| {
        let (dx, dy) = ((x as f32 + 0.5 - c) / r, (c - y as f32 - 0.5) / r);
        let d2 = dx * dx + dy * dy;
        if d2 >= 1.0 {
            return [0, 0, 0];
        }
        let n = normal([dx, dy, (1.0 - d2).sqrt()]);
        let dot = |a: [f32; 3], b: [f32; 3]| (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).max(0.0);
        let diff = dot(n, light);
        let spec = dot(n, half).powf(60.0);
        let base = [0.8f32, 0.25, 0.2];
        let enc = encode_srgb8_exact;
        [
            enc(0.03 + base[0] * diff + spec),
            enc(0.03 + base[1] * diff + spec),
            enc(0.03 + base[2] * diff + spec),
        ]
    })
}

/// Per-pixel max-channel error and (RMSE, max) against `reference`.
fn error_of(img: &Image, reference: &Image) -> (ErrorMap, f32, f32) {
    let (w, h) = (img.width(), img.height());
    let mut levels = Vec::new();
    let mut sq = 0.0f64;
    for y in 0..h {
        for x in 0..w {
            let (a, b) = (img.pixel(x, y), reference.pixel(x, y));
            let e = (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap_or(0);
            for k in 0..3 {
                sq += f64::from(a[k].abs_diff(b[k])).powi(2);
            }
            levels.push(f32::from(e));
        }
    }
    let rmse = (sq / (3.0 * f64::from(w * h))).sqrt() as f32;
    let max = levels.iter().copied().fold(0.0, f32::max);
    (
        ErrorMap {
            width: w,
            height: h,
            levels,
        },
        rmse,
        max,
    )
}

/// Writes /tmp/sheet_demo.png from synthetic data, for looking at the
/// design; only when SHADELAB_SHEET_DEMO is set.
#[test]
fn demo_sheet() {
    if std::env::var_os("SHADELAB_SHEET_DEMO").is_none() {
        return;
    }
    let size = std::env::var("SHADELAB_SHEET_DEMO")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(512);
    // Facets: quantize the normal's longitude/latitude (16x8 sphere).
    let facet = |n: [f32; 3]| {
        let lon = n[0].atan2(n[2]);
        let lat = n[1].asin();
        let q = |v: f32, step: f32| ((v / step).floor() + 0.5) * step;
        let (lon, lat) = (
            q(lon, std::f32::consts::TAU / 16.0),
            q(lat, std::f32::consts::PI / 8.0),
        );
        [lat.cos() * lon.sin(), lat.sin(), lat.cos() * lon.cos()]
    };
    let reference = fake_sphere(size, |n| n);
    let flat = fake_sphere(size, facet);
    // "Gouraud": blend the facet normal with the true one (a cheap stand-in).
    let gouraud = fake_sphere(size, |n| {
        let f = facet(n);
        let m = [
            0.5 * (n[0] + f[0]),
            0.5 * (n[1] + f[1]),
            0.5 * (n[2] + f[2]),
        ];
        let l = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt().max(1e-6);
        [m[0] / l, m[1] / l, m[2] / l]
    });
    let phong = fake_sphere(size, |n| [n[0] * 1.01, n[1], n[2] * 0.995]);
    let mut columns = vec![Column {
        title: "exact".into(),
        subtitle: vec!["analytic normals".into(), "2.05 ms / frame".into()],
        image: reference.clone(),
        error: None,
        figures: vec![("coverage".into(), "88,624 px".into())],
        note: Some("ground truth (ray-cast reference)".into()),
    }];
    for (name, img, ms) in [
        ("flat", flat, "1.12"),
        ("gouraud", gouraud, "1.40"),
        ("phong", phong, "2.31"),
    ] {
        let (map, rmse, max) = error_of(&img, &reference);
        let psnr = 20.0 * (255.0 / rmse.max(1e-3)).log10();
        columns.push(Column {
            title: name.into(),
            subtitle: vec!["1,792 triangles".into(), format!("{ms} ms / frame")],
            image: img,
            error: Some(map),
            figures: vec![
                ("RMSE".into(), format!("{rmse:.2}")),
                ("max error".into(), format!("{max:.0}")),
                ("PSNR".into(), format!("{psnr:.1} dB")),
                ("highlight".into(), "6.5 px".into()),
            ],
            note: (name == "flat").then(|| "one normal per triangle: facets are expected".into()),
        });
    }
    let s = size as u32;
    let sheet = Sheet {
        title: format!("shadelab compare: sphere:16x8, {s}x{s}"),
        notes: vec![
            "Error = max over R, G, B of |mode − reference| in 8-bit sRGB levels. RMSE over all pixels and \
             channels; PSNR = 20·log10(255 / RMSE)."
                .into(),
            "Scene: one red plastic sphere, one directional light from the upper left, Blinn-Phong exponent 60."
                .into(),
        ],
        columns,
        error_scale: 32.0,
        inset: Some(Inset { x: s * 3 / 10, y: s * 27 / 100, size: (s / 16).max(1) }),
    };
    let out = draw(&sheet).expect("draws");
    out.save_png(std::path::Path::new("/tmp/sheet_demo.png"))
        .expect("saves");
}
