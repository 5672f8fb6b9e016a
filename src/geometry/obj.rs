//! Wavefront OBJ loading.
//!
//! `tobj` does the triangulation and the single indexing, but on its own it
//! is too lenient for a renderer that promises exact results. tobj 4.0.5
//! accepts NaN and infinite coordinates; reads index 0, or -(n+1), in the
//! `vt`/`vn` slot as "no index"; drops dangling normal indices when the file
//! has no `vn` at all; accepts 1- and 2-corner faces; turns `l` polylines
//! into triangles; divides positions by a fourth `v` value; misaligns
//! `normals` with `positions` when only some corners have normals; splits
//! vertices by texture coordinate even though those are unused here, and
//! across groups; loses the first statement behind a UTF-8 byte-order mark;
//! and gives no line numbers. It also refuses files for reasons a loader of
//! geometry need not care about (an inline `#` comment, an empty `usemtl`,
//! partial vertex colours, non-UTF-8 bytes in a material name), and its MTL
//! parser panics on a short `Kd` line.
//!
//! So every line is checked here first, with its line number, and tobj is
//! then given a normalized copy of just the geometry (`v`, `vn` and `f` with
//! absolute indices, no `mtllib`) that it cannot misread. In that copy each
//! vertex holds its own index in place of its coordinates: tobj decides the
//! triangles and which (position, normal) pairs become vertices, and the
//! values come from the checked geometry without a second parse.

use std::borrow::Cow;
use std::io::Read as _;
use std::path::Path;

use glam::Vec3;

use super::mesh::{MAX_TRIANGLES, MAX_VERTICES};
use super::normals::{estimate_vertex_normals, VertexNormals};
use super::Mesh;
use crate::error::{clip, Error, Result};

/// The largest OBJ file [`load_obj`] reads: 2³⁰ bytes (1 GiB). Larger
/// files are refused with [`Error::Limit`] before they are read; the
/// triangle and vertex limits ([`MAX_TRIANGLES`], [`MAX_VERTICES`]) are
/// checked on a first pass over the text, before the geometry is stored.
pub const MAX_OBJ_BYTES: u64 = 1 << 30;

/// Loads an OBJ file as a [`Mesh`] named by the file name.
///
/// Polygons are fan-triangulated in the file's winding, and every distinct
/// (position, normal) index pair becomes one vertex; texture coordinates,
/// materials, groups, lines and points are ignored, and all objects and
/// groups are merged. Corners without a `vn` get area-weighted normals
/// estimated from the faces (see [`VertexNormals::Area`]).
///
/// Indices are 1-based; negative ones count back from the last element
/// defined so far; positive ones may refer forward. A `\` at the end of a
/// line continues it, `#` starts a comment anywhere, and UTF-8 and UTF-16
/// byte-order marks are understood.
///
/// # Errors
///
/// [`Error::Io`] when the file cannot be read (a folder, say), and
/// [`Error::Obj`], with the line number where there is one, for an
/// unparsable or non-finite number, a `v` with fewer than 3 numbers or a
/// `vn` without exactly 3, a face with fewer than 3 corners, an index that
/// is malformed, zero or out of range, and a file without faces. A
/// zero-length `vn` counts as no normal: corners using it get a computed
/// one. [`Error::Limit`] for a file over [`MAX_OBJ_BYTES`], or with more
/// than [`MAX_TRIANGLES`] triangles or [`MAX_VERTICES`] `v` or `vn`
/// statements. Quoted input is clipped and escaped (see [`crate::error`]).
pub fn load_obj(path: &Path) -> Result<Mesh> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let too_big = |count| Error::limit(path.display().to_string(), "bytes", count, MAX_OBJ_BYTES);
    // The size first, so a huge file is refused without reading it; then a
    // bounded read, for files whose size the metadata does not tell
    // (`/dev/zero`, a pipe, a file still growing).
    let len = file.metadata().map_err(io)?.len();
    if len > MAX_OBJ_BYTES {
        return Err(too_big(len));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(MAX_OBJ_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_OBJ_BYTES {
        return Err(too_big(bytes.len() as u64));
    }
    let geometry = scan_bytes(&bytes, path)?;
    // The text is not needed any more: free it before tobj's copies.
    drop(bytes);
    build(path, geometry)
}

/// Parses OBJ text already in memory, exactly as [`load_obj`] parses a
/// file; `path` names the mesh and appears in error messages.
///
/// # Errors
///
/// As [`load_obj`], without the I/O ones.
pub fn parse_obj(bytes: &[u8], path: &Path) -> Result<Mesh> {
    if bytes.len() as u64 > MAX_OBJ_BYTES {
        let n = bytes.len() as u64;
        return Err(Error::limit(
            path.display().to_string(),
            "bytes",
            n,
            MAX_OBJ_BYTES,
        ));
    }
    build(path, scan_bytes(bytes, path)?)
}

fn obj_err(path: &Path, line: Option<usize>, reason: String) -> Error {
    Error::Obj {
        path: path.to_path_buf(),
        line,
        reason,
    }
}

/// Decodes and checks the text.
fn scan_bytes(bytes: &[u8], path: &Path) -> Result<Geometry> {
    let text = decode(bytes).map_err(|reason| obj_err(path, None, reason))?;
    scan(&text).map_err(|e| match e {
        ScanError::At(line, reason) => obj_err(path, line, reason),
        ScanError::Limit(what, count, limit) => {
            Error::limit(path.display().to_string(), what, count, limit)
        }
    })
}

/// Triangulates checked geometry and builds the mesh.
fn build(path: &Path, geometry: Geometry) -> Result<Mesh> {
    let err = |line: Option<usize>, reason: String| obj_err(path, line, reason);
    let Triangulated {
        positions,
        normals: raw_normals,
        triangles,
    } = triangulate_with_tobj(geometry).map_err(|reason| err(None, reason))?;

    // A zero normal is the placeholder of corners without a usable `vn`.
    let needs_estimate = raw_normals.contains(&Vec3::ZERO);
    let estimated = if needs_estimate {
        estimate_vertex_normals(&positions, &triangles, VertexNormals::Area)
    } else {
        Vec::new()
    };
    let normals = raw_normals
        .iter()
        .enumerate()
        .map(|(i, &n)| {
            if n == Vec3::ZERO {
                estimated[i]
            } else {
                // Normalize in f64: a normal like (1e30, 1e30, 1e30) is fine
                // but its f32 length would overflow.
                n.as_dvec3().normalize().as_vec3()
            }
        })
        .collect();
    drop(raw_normals);
    drop(estimated);

    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string());
    Mesh::new(name, positions, normals, triangles).map_err(|e| match e {
        Error::Mesh(reason) => err(None, reason),
        other => other,
    })
}

/// Text from the file's bytes. Only the statements we read must be valid
/// text: a Latin-1 byte in a material name must not sink the file, so
/// invalid UTF-8 becomes U+FFFD, which then fails number parsing (with a
/// line number) only if it is inside geometry.
fn decode(bytes: &[u8]) -> Result<Cow<'_, str>, String> {
    let utf16 = |rest: &[u8], big_endian: bool| -> Result<Cow<'_, str>, String> {
        if !rest.len().is_multiple_of(2) {
            return Err("UTF-16 text with an odd number of bytes".into());
        }
        let units = rest.chunks_exact(2).map(|b| {
            if big_endian {
                u16::from_be_bytes([b[0], b[1]])
            } else {
                u16::from_le_bytes([b[0], b[1]])
            }
        });
        Ok(Cow::Owned(
            char::decode_utf16(units)
                .map(|c| c.unwrap_or(char::REPLACEMENT_CHARACTER))
                .collect(),
        ))
    };
    if let Some(rest) = bytes.strip_prefix(b"\xEF\xBB\xBF") {
        Ok(String::from_utf8_lossy(rest))
    } else if let Some(rest) = bytes.strip_prefix(b"\xFE\xFF") {
        utf16(rest, true)
    } else if let Some(rest) = bytes.strip_prefix(b"\xFF\xFE") {
        utf16(rest, false)
    } else {
        Ok(String::from_utf8_lossy(bytes))
    }
}

/// Statements joined across `\` continuations, comments removed, each with
/// the 1-based number of its first physical line. An iterator, not a list,
/// so a file of a billion empty lines costs nothing per line.
fn logical_lines(text: &str) -> LogicalLines<'_> {
    LogicalLines {
        lines: text.split('\n').enumerate(),
    }
}

struct LogicalLines<'a> {
    lines: std::iter::Enumerate<std::str::Split<'a, char>>,
}

impl<'a> Iterator for LogicalLines<'a> {
    type Item = (usize, Cow<'a, str>);

    fn next(&mut self) -> Option<Self::Item> {
        let mut pending: Option<(usize, String)> = None;
        loop {
            let Some((i, raw)) = self.lines.next() else {
                return pending.map(|(first, joined)| (first, Cow::Owned(joined)));
            };
            let raw = raw.strip_suffix('\r').unwrap_or(raw);
            // Comments go first, so a comment ending in `\` (a Windows path,
            // say) cannot swallow the next statement.
            let line = raw.find('#').map_or(raw, |at| &raw[..at]);
            let (body, continued) = match line.trim_end().strip_suffix('\\') {
                Some(body) => (body, true),
                None => (line, false),
            };
            match pending.take() {
                None if !continued => return Some((i + 1, Cow::Borrowed(body))),
                None => pending = Some((i + 1, format!("{body} "))),
                Some((first, mut joined)) => {
                    joined.push_str(body);
                    if !continued {
                        return Some((first, Cow::Owned(joined)));
                    }
                    joined.push(' ');
                    pending = Some((first, joined));
                }
            }
        }
    }
}

/// One face corner, as 0-based indices into the file's arrays (they fit:
/// the counts are at most [`MAX_VERTICES`]).
#[derive(Debug, Clone, Copy)]
struct Corner {
    v: u32,
    /// The normal's index plus one; 0 where the corner has none.
    vn: u32,
}

/// The validated geometry of a file.
#[derive(Debug, Default)]
struct Geometry {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    corners: Vec<Corner>,
    /// Each face's corner count; the corners are consecutive in `corners`.
    face_sizes: Vec<u32>,
    /// The number of triangles the faces make.
    triangles: usize,
}

/// Element kinds, for index resolution and messages.
#[derive(Clone, Copy)]
enum Kind {
    Position,
    Texcoord,
    Normal,
}

impl Kind {
    fn singular(self) -> &'static str {
        match self {
            Kind::Position => "vertex",
            Kind::Texcoord => "texture coordinate",
            Kind::Normal => "normal",
        }
    }

    fn plural(self) -> &'static str {
        match self {
            Kind::Position => "vertices",
            Kind::Texcoord => "texture coordinates",
            Kind::Normal => "normals",
        }
    }
}

/// Why [`scan`] refused a file.
#[derive(Debug)]
enum ScanError {
    /// Malformed, on a line where there is one.
    At(Option<usize>, String),
    /// Over a limit: what, how many, the limit.
    Limit(&'static str, u64, u64),
}

/// Totals of a first pass over the file.
#[derive(Debug, Default)]
struct Counts {
    /// `v`, `vt` and `vn` statements.
    elements: [usize; 3],
    faces: usize,
    corners: usize,
    triangles: u64,
}

/// Counts statements, corners and triangles without storing anything, so
/// the limits are checked before the geometry is allocated.
fn count(text: &str) -> Result<Counts, ScanError> {
    let mut c = Counts::default();
    for (_, line) in logical_lines(text) {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => c.elements[0] += 1,
            Some("vt") => c.elements[1] += 1,
            Some("vn") => c.elements[2] += 1,
            Some("f") => {
                let n = words.count();
                c.faces += 1;
                c.corners += n;
                c.triangles += n.saturating_sub(2) as u64;
            }
            _ => {}
        }
    }
    if c.triangles > MAX_TRIANGLES {
        return Err(ScanError::Limit("triangles", c.triangles, MAX_TRIANGLES));
    }
    for (n, what) in [
        (c.elements[0], "`v` statements"),
        (c.elements[2], "`vn` statements"),
    ] {
        if n as u64 > MAX_VERTICES {
            return Err(ScanError::Limit(what, n as u64, MAX_VERTICES));
        }
    }
    Ok(c)
}

/// Checks every statement and collects the geometry.
fn scan(text: &str) -> Result<Geometry, ScanError> {
    // Positive indices may point forward, so they are checked against the
    // file's totals; counting first also keeps the errors in line order.
    let counts = count(text)?;
    let totals = counts.elements;

    let mut g = Geometry {
        positions: Vec::with_capacity(totals[0]),
        normals: Vec::with_capacity(totals[2]),
        // A file with more corners than three per triangle has a face of
        // fewer than three corners, which stops the scan.
        corners: Vec::with_capacity(counts.corners.min(3 * counts.triangles as usize)),
        face_sizes: Vec::with_capacity(counts.faces.min(counts.triangles as usize)),
        triangles: 0,
    };
    let mut texcoords = 0usize;
    for (number, line) in logical_lines(text) {
        let at = |reason: String| ScanError::At(Some(number), reason);
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let (n, xyz) = parse_numbers(words, "vertex").map_err(at)?;
                if n < 3 {
                    return Err(at(format!("`v` needs at least 3 coordinates, found {n}")));
                }
                // A fourth number is a weight for rational curves, meaningless
                // for polygons (tobj would divide by it); more are colours.
                g.positions.push(xyz);
            }
            Some("vn") => {
                let (n, xyz) = parse_numbers(words, "normal").map_err(at)?;
                if n != 3 {
                    return Err(at(format!("`vn` needs exactly 3 coordinates, found {n}")));
                }
                g.normals.push(xyz);
            }
            Some("vt") => {
                let (n, _) = parse_numbers(words, "texture").map_err(at)?;
                if n == 0 || n > 3 {
                    return Err(at(format!("`vt` needs 1 to 3 coordinates, found {n}")));
                }
                texcoords += 1;
            }
            Some("f") => {
                let so_far = [g.positions.len(), texcoords, g.normals.len()];
                let start = g.corners.len();
                for word in words {
                    let corner = parse_corner(word, so_far, totals).map_err(at)?;
                    g.corners.push(corner);
                }
                let size = g.corners.len() - start;
                if size < 3 {
                    return Err(at(format!("a face needs at least 3 corners, found {size}")));
                }
                // At most 3 · MAX_TRIANGLES, so it fits.
                g.face_sizes.push(size as u32);
                g.triangles += size - 2;
            }
            // Everything else (o, g, s, usemtl, mtllib, l, p, vp, curves, and
            // unknown extensions) carries nothing a triangle mesh needs.
            _ => {}
        }
    }

    if g.face_sizes.is_empty() {
        return Err(ScanError::At(
            None,
            format!(
                "no faces (`f` statements) to render; the file has {} vertices (`l` and `p` elements are ignored)",
                g.positions.len()
            ),
        ));
    }

    // A `vn 0 0 0` has no direction: corners using it are treated like
    // corners without a normal and get a computed one (real exporters write
    // such normals for degenerate faces, e.g. assimp's spider.obj).
    Ok(g)
}

/// Parses the numbers of a `v`, `vn` or `vt` statement, all of which must be
/// finite: NaN and ±inf (tobj accepts both, and `1e39` overflows to inf)
/// would poison every computation they touch. Returns how many there are
/// and the first three (zero where absent).
fn parse_numbers<'a>(
    words: impl Iterator<Item = &'a str>,
    what: &str,
) -> Result<(usize, [f32; 3]), String> {
    let mut first = [0.0; 3];
    let mut n = 0;
    for word in words {
        let x: f32 = word
            .parse()
            .map_err(|_| format!("{what} coordinate `{}` is not a number", clip(word)))?;
        if !x.is_finite() {
            return Err(format!("{what} coordinate `{}` is not finite", clip(word)));
        }
        if let Some(slot) = first.get_mut(n) {
            *slot = x;
        }
        n += 1;
    }
    Ok((n, first))
}

/// Parses `v`, `v/vt`, `v//vn` or `v/vt/vn`. `so_far` and `totals` count
/// positions, texture coordinates and normals (defined before this face, and
/// in the whole file).
fn parse_corner(word: &str, so_far: [usize; 3], totals: [usize; 3]) -> Result<Corner, String> {
    let mut fields = word.split('/');
    let v = fields.next().unwrap_or_default();
    let vt = fields.next().unwrap_or_default();
    let vn = fields.next().unwrap_or_default();
    if fields.next().is_some() {
        return Err(format!(
            "face corner `{}` has more than 3 `/`-separated indices",
            clip(word)
        ));
    }
    if v.is_empty() {
        return Err(format!("face corner `{}` has no vertex index", clip(word)));
    }
    let v = resolve(v, Kind::Position, so_far[0], totals[0])?;
    // Texture coordinates are unused, but a bad index means a broken file.
    if !vt.is_empty() {
        resolve(vt, Kind::Texcoord, so_far[1], totals[1])?;
    }
    let vn = if vn.is_empty() {
        0
    } else {
        resolve(vn, Kind::Normal, so_far[2], totals[2])? + 1
    };
    Ok(Corner { v, vn })
}

/// A 1-based or negative (relative) OBJ index as a 0-based one. `total`
/// and `so_far` are at most [`MAX_VERTICES`], so the result fits a `u32`.
fn resolve(text: &str, kind: Kind, so_far: usize, total: usize) -> Result<u32, String> {
    use std::num::IntErrorKind;
    let name = kind.singular();
    let plural = kind.plural();
    let k: i64 = text.parse().map_err(|e: std::num::ParseIntError| {
        let text = clip(text);
        match e.kind() {
            // Past ±2⁶³: out of range whatever the file holds.
            IntErrorKind::PosOverflow => {
                format!("{name} index `{text}` is out of range (the file has {total} {plural})")
            }
            IntErrorKind::NegOverflow => format!(
                "{name} index `{text}` is out of range ({so_far} {plural} defined before this face)"
            ),
            _ => format!("{name} index `{text}` is not a whole number"),
        }
    })?;
    if k == 0 {
        return Err(format!(
            "{name} index 0 is invalid (OBJ indices start at 1)"
        ));
    }
    let i = if k > 0 {
        // No cast of `k` to a narrower type before the range check: an
        // index past 2³² must not wrap onto a real vertex.
        let i = k as u64 - 1;
        if i >= total as u64 {
            return Err(format!(
                "{name} index {k} is out of range (the file has {total} {plural})"
            ));
        }
        i
    } else {
        // `so_far` fits an i64 (it counts lines in memory) and `k` < 0, so
        // this cannot overflow.
        let i = so_far as i64 + k;
        if i < 0 {
            return Err(format!(
                "{name} index {k} is out of range ({so_far} {plural} defined before this face)"
            ));
        }
        i as u64
    };
    u32::try_from(i).map_err(|_| format!("{name} index {k} is out of range"))
}

/// tobj's output, merged over its models.
struct Triangulated {
    positions: Vec<Vec3>,
    /// Zero where the file gave no normal.
    normals: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

/// Splits a vertex or normal index (at most [`MAX_VERTICES`]) into two
/// small integers, which any float type holds exactly, for the copy of
/// the file that tobj reads.
const INDEX_SPLIT: u32 = 13;

/// Appends `n` in decimal: the copy for tobj is mostly small integers, and
/// `write!` spends more on its formatting machinery than on the digits.
fn push_decimal(out: &mut Vec<u8>, mut n: u32) {
    let mut digits = [0u8; 10];
    let mut i = digits.len();
    loop {
        i -= 1;
        digits[i] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    out.extend_from_slice(&digits[i..]);
}

/// Appends `tag hi lo 0`: index `i` as the two halves of [`INDEX_SPLIT`].
fn push_index_vertex(out: &mut Vec<u8>, tag: &[u8], i: u32) {
    out.extend_from_slice(tag);
    push_decimal(out, i >> INDEX_SPLIT);
    out.push(b' ');
    push_decimal(out, i & ((1 << INDEX_SPLIT) - 1));
    out.extend_from_slice(b" 0\n");
}

/// The index that [`push_index_vertex`] wrote into a vertex's first two
/// coordinates, or `None` if tobj gave back something else.
fn index_of(hi: impl Into<f64>, lo: impl Into<f64>) -> Option<usize> {
    let (hi, lo) = (hi.into(), lo.into());
    // Integers below 2²⁴ are exact in f32.
    let whole = |x: f64, below: u32| x >= 0.0 && x.fract() == 0.0 && x < below as f64;
    (whole(hi, 1 << 24) && whole(lo, 1 << INDEX_SPLIT))
        .then_some(((hi as usize) << INDEX_SPLIT) | lo as usize)
}

/// Runs tobj on the validated geometry for its triangulation and single
/// indexing.
///
/// tobj is given each vertex's index in place of its coordinates (see
/// [`push_index_vertex`]) and the vertices' values are taken from the
/// geometry, already parsed and checked here: printing every coordinate
/// for tobj to parse again took a fifth of the instructions of loading a
/// Stanford bunny.
fn triangulate_with_tobj(g: Geometry) -> Result<Triangulated, String> {
    let Geometry {
        positions: values,
        normals: normal_values,
        corners,
        face_sizes,
        triangles: expected_triangles,
    } = g;

    // Every corner gets a normal index, so tobj keeps normals aligned with
    // positions: corners without one use the placeholder at index 1, which
    // reads as index 0, "no normal"; the file's normal `k` (counted from
    // 0) reads as `k + 1`. Leaving out `vt`, `o`, `g` and `usemtl` makes tobj key
    // vertices by (position, normal) alone and keep one model, so vertices
    // are shared across groups and texture seams as the mesh expects.
    let mut obj: Vec<u8> = Vec::with_capacity(
        16 * (values.len() + normal_values.len()) + 12 * corners.len() + 2 * face_sizes.len(),
    );
    obj.extend_from_slice(b"vn 0 0 0\n");
    for i in 0..values.len() as u32 {
        push_index_vertex(&mut obj, b"v ", i);
    }
    for i in 1..=normal_values.len() as u32 {
        push_index_vertex(&mut obj, b"vn ", i);
    }
    let mut rest = corners.iter();
    for &size in &face_sizes {
        obj.push(b'f');
        for c in rest.by_ref().take(size as usize) {
            obj.push(b' ');
            push_decimal(&mut obj, c.v + 1);
            obj.extend_from_slice(b"//");
            push_decimal(&mut obj, c.vn + 1);
        }
        obj.push(b'\n');
    }
    drop((corners, face_sizes));

    // With tobj's `merging` or `reordering` features (which another crate
    // could switch on) the options gain fields; their defaults are right.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // No `mtllib` is passed on, so the material loader is never called;
    // materials are not the renderer's business.
    let (models, _materials) = tobj::load_obj_buf(&mut obj.as_slice(), &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| format!("tobj rejected the validated geometry: {e}"))?;
    drop(obj);

    let inconsistent = || "tobj returned inconsistent arrays".to_string();
    let vertices: usize = models.iter().map(|m| m.mesh.positions.len() / 3).sum();
    let mut positions = Vec::with_capacity(vertices);
    let mut normals = Vec::with_capacity(vertices);
    let mut triangles = Vec::with_capacity(expected_triangles);
    // Each model is freed once copied.
    for model in models {
        let m = &model.mesh;
        if m.positions.len() % 3 != 0
            || m.normals.len() != m.positions.len()
            || m.indices.len() % 3 != 0
        {
            return Err(inconsistent());
        }
        let base = positions.len();
        for (p, n) in m.positions.chunks_exact(3).zip(m.normals.chunks_exact(3)) {
            let v = index_of(p[0], p[1])
                .and_then(|i| values.get(i))
                .ok_or_else(inconsistent)?;
            positions.push(Vec3::from_array(*v));
            let normal = match index_of(n[0], n[1]).ok_or_else(inconsistent)? {
                0 => Vec3::ZERO,
                k => Vec3::from_array(*normal_values.get(k - 1).ok_or_else(inconsistent)?),
            };
            normals.push(normal);
        }
        for t in m.indices.chunks_exact(3) {
            let mut tri = [0u32; 3];
            for (out, &i) in tri.iter_mut().zip(t) {
                *out = u32::try_from(base + i as usize)
                    .map_err(|_| "too many vertices".to_string())?;
            }
            triangles.push(tri);
        }
    }
    // A cheap guard against tobj changing how it triangulates.
    if triangles.len() != expected_triangles {
        return Err(format!(
            "tobj made {} triangles where {expected_triangles} were expected",
            triangles.len()
        ));
    }
    Ok(Triangulated {
        positions,
        normals,
        triangles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuations_and_comments() {
        let got: Vec<_> = logical_lines("v 1 \\\n 2 3 # c\r\n# a\\\nf 1 2 3\\")
            .map(|(n, l)| (n, l.trim().to_string()))
            .collect();
        assert_eq!(
            got,
            vec![
                (1, "v 1   2 3".to_string()),
                (3, String::new()),
                (4, "f 1 2 3".to_string())
            ]
        );
    }

    #[test]
    fn relative_and_forward_indices() {
        assert_eq!(resolve("-1", Kind::Position, 3, 5).unwrap(), 2);
        assert_eq!(resolve("-3", Kind::Position, 3, 5).unwrap(), 0);
        assert!(resolve("-4", Kind::Position, 3, 5).is_err());
        assert_eq!(resolve("5", Kind::Position, 3, 5).unwrap(), 4);
        assert!(resolve("6", Kind::Position, 3, 5).is_err());
        assert!(resolve("0", Kind::Normal, 3, 5).is_err());
        assert!(resolve("-9223372036854775808", Kind::Normal, 3, 5).is_err());
        assert!(resolve("99999999999999999999", Kind::Normal, 3, 5).is_err());
    }

    #[test]
    fn decodes_byte_order_marks() {
        assert_eq!(decode(b"\xEF\xBB\xBFv").unwrap(), "v");
        assert_eq!(decode(b"\xFE\xFF\x00v\x00n").unwrap(), "vn");
        assert_eq!(decode(b"\xFF\xFEv\x00").unwrap(), "v");
        assert!(decode(b"\xFF\xFEv").is_err());
    }

    /// The copy for tobj names each vertex by its index; every index up to
    /// the vertex limit comes back whole, and anything that is not such an
    /// index is refused rather than misread.
    #[test]
    fn vertex_indices_round_trip_through_the_copy_for_tobj() {
        let last = MAX_VERTICES as u32;
        for i in [
            0,
            1,
            9,
            10,
            8191,
            8192,
            8193,
            1 << 24,
            (1 << 24) + 1,
            last - 1,
            last,
        ] {
            let mut text = Vec::new();
            push_index_vertex(&mut text, b"v ", i);
            let line = std::str::from_utf8(&text).unwrap();
            let n: Vec<f32> = line[2..]
                .split_whitespace()
                .map(|w| w.parse().unwrap())
                .collect();
            assert_eq!(n.len(), 3, "{line:?}");
            assert_eq!(n[2], 0.0);
            assert_eq!(index_of(n[0], n[1]), Some(i as usize), "{line:?}");
        }
        for (hi, lo) in [
            (-1.0, 0.0),
            (0.5, 0.0),
            (0.0, 8192.0),
            (16777216.0, 0.0),
            (f32::NAN, 0.0),
        ] {
            assert_eq!(index_of(hi, lo), None, "{hi} {lo}");
        }
    }

    /// Values are the checked geometry's own: not printed and parsed again,
    /// so the smallest subnormal, the largest float and negative zero keep
    /// their bits, and each vertex keeps its own normal.
    #[test]
    fn coordinates_keep_their_bits() {
        let text = "v 1e-45 -0.0 3.4028235e38\nv 0.1 0.2 0.3\nv -7 8 9.000001\n\
                    vn 0 0 1\nvn 0 1 0\nf 1//2 2//1 3\n";
        let mesh = parse_obj(text.as_bytes(), Path::new("bits.obj")).unwrap();
        let bits = |v: Vec3| v.to_array().map(f32::to_bits);
        let want = [
            [1e-45f32, -0.0, 3.4028235e38],
            [0.1, 0.2, 0.3],
            [-7.0, 8.0, 9.000001],
        ];
        let got: Vec<_> = mesh.positions().iter().map(|&p| bits(p)).collect();
        assert_eq!(got, want.map(|p| p.map(f32::to_bits)).to_vec());
        assert_eq!(mesh.normals()[0], Vec3::Y);
        assert_eq!(mesh.normals()[1], Vec3::Z);
        assert!(mesh.normals()[2].is_normalized());
    }
}
