//! eucpeer: shadelab's euc peer for `scripts/bench.sh`.
//!
//! Renders one OBJ mesh with Phong or Gouraud shading through the `euc`
//! 0.5.3 software rasterizer (RGBA8 colour, f32 depth, depth test
//! `IfLessWrite`) by the conventions of shadelab's docs, times the frames
//! and prints one JSON line; `--out FILE.ppm` writes the last frame.
//!
//! A frame is clearing colour and depth plus one euc draw call of the whole
//! mesh. euc 0.5.3 has no threads, so this peer has none either.

use std::collections::HashMap;
use std::fmt::Display;
use std::process::exit;
use std::str::FromStr;
use std::time::Instant;

use euc::buffer::Buffer2d;
use euc::rasterizer::{BackfaceCullingDisabled, Triangles};
use euc::{Interpolate, Pipeline, Target};
use glam::{Mat4, Vec3};

const USAGE: &str = "\
usage: eucpeer --obj FILE.obj [--mode phong|gouraud] [--width W] [--height H]
               [--eye x,y,z] [--target x,y,z] [--up x,y,z] [--fov DEG] [--near N] [--far F]
               [--light-dir x,y,z] [--light-color r,g,b] [--albedo r,g,b] [--ambient A]
               [--kd K] [--ks K] [--shininess S] [--frames N] [--warmup N] [--threads 1]
               [--out FILE.ppm]
Defaults as in shadelab: 512x512, eye 0,0,3, fov 45, light-dir 1,1,1, albedo 0.8,0.2,0.2,
ambient 0.05, kd 1, ks 0.5, shininess 64; frames 50, warmup 5.";

fn fail(msg: impl Display) -> ! {
    eprintln!("eucpeer: error: {msg}");
    exit(2);
}

struct Opts {
    obj: String,
    out: Option<String>,
    gouraud: bool,
    width: usize,
    height: usize,
    frames: usize,
    warmup: usize,
    eye: Vec3,
    target: Vec3,
    up: Vec3,
    fov: f32,
    near: f32,
    far: f32,
    light: Light,
}

/// The lighting of the shading equation; `dir` is unit, toward the light.
#[derive(Clone, Copy)]
struct Light {
    eye: Vec3,
    dir: Vec3,
    color: Vec3,
    albedo: Vec3,
    ambient: f32,
    kd: f32,
    ks: f32,
    shininess: f32,
}

impl Light {
    /// Linear colour at `p` with unit normal `n` (white Phong specular,
    /// local viewer), clamped to [0, 1].
    #[inline(always)]
    fn shade(&self, p: Vec3, n: Vec3) -> Vec3 {
        let v = (self.eye - p).normalize_or_zero();
        let ndl = n.dot(self.dir);
        let diffuse = self.kd * self.albedo * ndl.max(0.0);
        let mut spec = 0.0;
        if ndl > 0.0 {
            let r = 2.0 * ndl * n - self.dir;
            spec = self.ks * r.dot(v).max(0.0).powf(self.shininess);
        }
        let c = self.ambient * self.albedo + self.color * (diffuse + Vec3::splat(spec));
        c.clamp(Vec3::ZERO, Vec3::ONE)
    }
}

fn parse<T: FromStr>(key: &str, s: &str) -> T {
    s.parse()
        .unwrap_or_else(|_| fail(format!("{key}: '{s}' is not valid")))
}

fn num(key: &str, s: &str) -> f32 {
    let v: f32 = parse(key, s);
    if !v.is_finite() {
        fail(format!("{key}: '{s}' is not finite"));
    }
    v
}

fn triple(key: &str, s: &str) -> Vec3 {
    let v: Vec<f32> = s.split(',').map(|t| num(key, t)).collect();
    match v[..] {
        [x, y, z] => Vec3::new(x, y, z),
        _ => fail(format!("{key}: '{s}' is not x,y,z")),
    }
}

fn options() -> Opts {
    let mut o = Opts {
        obj: String::new(),
        out: None,
        gouraud: false,
        width: 512,
        height: 512,
        frames: 50,
        warmup: 5,
        eye: Vec3::new(0.0, 0.0, 3.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov: 45.0,
        near: 0.1,
        far: 100.0,
        light: Light {
            eye: Vec3::ZERO,
            dir: Vec3::ONE,
            color: Vec3::ONE,
            albedo: Vec3::new(0.8, 0.2, 0.2),
            ambient: 0.05,
            kd: 1.0,
            ks: 0.5,
            shininess: 64.0,
        },
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "-h" || arg == "--help" {
            println!("{USAGE}");
            exit(0);
        }
        let (key, val) = match arg.split_once('=') {
            Some((k, v)) => (k.to_string(), v.to_string()),
            None => {
                let v = args
                    .next()
                    .unwrap_or_else(|| fail(format!("{arg} needs a value")));
                (arg, v)
            }
        };
        let (k, v) = (key.as_str(), val.as_str());
        let l = &mut o.light;
        match k {
            "--obj" => o.obj = val,
            "--out" => o.out = Some(val),
            "--mode" => {
                o.gouraud = match v {
                    "gouraud" => true,
                    "phong" => false,
                    _ => fail(format!("--mode: '{v}' is not phong or gouraud")),
                }
            }
            "--width" => o.width = parse(k, v),
            "--height" => o.height = parse(k, v),
            "--frames" => o.frames = parse(k, v),
            "--warmup" => o.warmup = parse(k, v),
            "--threads" => {
                if v != "1" {
                    fail("euc 0.5.3 is single-threaded: --threads must be 1");
                }
            }
            "--eye" => o.eye = triple(k, v),
            "--target" => o.target = triple(k, v),
            "--up" => o.up = triple(k, v),
            "--fov" => o.fov = num(k, v),
            "--near" => o.near = num(k, v),
            "--far" => o.far = num(k, v),
            "--light-dir" => l.dir = triple(k, v),
            "--light-color" => l.color = triple(k, v),
            "--albedo" => l.albedo = triple(k, v),
            "--ambient" => l.ambient = num(k, v),
            "--kd" => l.kd = num(k, v),
            "--ks" => l.ks = num(k, v),
            "--shininess" => l.shininess = num(k, v),
            _ => fail(format!("unknown option {k} (see --help)")),
        }
    }
    if o.obj.is_empty() {
        fail("--obj FILE is required (see --help)");
    }
    if o.width == 0 || o.height == 0 || o.frames == 0 {
        fail("width, height and frames must be at least 1");
    }
    if !(o.fov > 0.0 && o.fov < 180.0 && o.near > 0.0 && o.far > o.near) {
        fail("need 0 < fov < 180 and 0 < near < far");
    }
    if o.light.dir == Vec3::ZERO || (o.target - o.eye).cross(o.up) == Vec3::ZERO {
        fail("light-dir must not be zero, and up not parallel to the view");
    }
    o.light.dir = o.light.dir.normalize();
    o.light.eye = o.eye;
    o
}

/// Triangles as a flat vertex-index list: one vertex per distinct (position,
/// normal) index pair of the OBJ, normals unit length. Without normals in
/// the file, the area-weighted vertex normals of the positions.
struct Mesh {
    pos: Vec<Vec3>,
    nrm: Vec<Vec3>,
    idx: Vec<u32>,
}

fn load(path: &str) -> Result<Mesh, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _) = tobj::load_obj(path, &opts).map_err(|e| format!("{path}: {e}"))?;
    let mut m = Mesh {
        pos: Vec::new(),
        nrm: Vec::new(),
        idx: Vec::new(),
    };
    for model in &models {
        let t = &model.mesh;
        let vec3s = |a: &[f32]| -> Vec<Vec3> { a.chunks_exact(3).map(Vec3::from_slice).collect() };
        let (pos, nrm) = (vec3s(&t.positions), vec3s(&t.normals));
        let bad = |i: u32, n: usize| i as usize >= n;
        if t.indices.iter().any(|&i| bad(i, pos.len())) {
            return Err(format!("{path}: a position index is out of range"));
        }
        if !nrm.is_empty() && t.normal_indices.len() == t.indices.len() {
            if t.normal_indices.iter().any(|&i| bad(i, nrm.len())) {
                return Err(format!("{path}: a normal index is out of range"));
            }
            let mut seen: HashMap<(u32, u32), u32> = HashMap::new();
            for (&p, &n) in t.indices.iter().zip(&t.normal_indices) {
                let next = m.pos.len() as u32;
                let i = *seen.entry((p, n)).or_insert(next);
                if i == next {
                    m.pos.push(pos[p as usize]);
                    m.nrm.push(nrm[n as usize].normalize_or_zero());
                }
                m.idx.push(i);
            }
        } else {
            // |cross(b - a, c - a)| is twice the area: the sum weights by area.
            let mut sum = vec![Vec3::ZERO; pos.len()];
            for c in t.indices.chunks_exact(3) {
                let [a, b, d] = [0, 1, 2].map(|k| pos[c[k] as usize]);
                let f = (b - a).cross(d - a);
                for &k in c {
                    sum[k as usize] += f;
                }
            }
            let base = m.pos.len() as u32;
            m.pos.extend_from_slice(&pos);
            m.nrm.extend(sum.into_iter().map(Vec3::normalize_or_zero));
            m.idx.extend(t.indices.iter().map(|&i| i + base));
        }
    }
    if m.idx.is_empty() {
        return Err(format!("{path}: no triangles"));
    }
    Ok(m)
}

/// Phong's varyings: world position and normal.
#[derive(Clone, Copy)]
struct PosNrm(Vec3, Vec3);

/// Gouraud's varying: the linear vertex colour.
#[derive(Clone, Copy)]
struct Colour(Vec3);

// euc interpolates perspective-correctly through these.
impl Interpolate for PosNrm {
    #[inline(always)]
    fn lerp2(a: Self, b: Self, x: f32, y: f32) -> Self {
        PosNrm(a.0 * x + b.0 * y, a.1 * x + b.1 * y)
    }
    #[inline(always)]
    fn lerp3(a: Self, b: Self, c: Self, x: f32, y: f32, z: f32) -> Self {
        PosNrm(a.0 * x + b.0 * y + c.0 * z, a.1 * x + b.1 * y + c.1 * z)
    }
}

impl Interpolate for Colour {
    #[inline(always)]
    fn lerp2(a: Self, b: Self, x: f32, y: f32) -> Self {
        Colour(a.0 * x + b.0 * y)
    }
    #[inline(always)]
    fn lerp3(a: Self, b: Self, c: Self, x: f32, y: f32, z: f32) -> Self {
        Colour(a.0 * x + b.0 * y + c.0 * z)
    }
}

/// Exact piecewise sRGB, then round(encoded * 255); alpha 255.
#[inline(always)]
fn rgba8(c: Vec3) -> [u8; 4] {
    let enc = |c: f32| {
        let c = c.clamp(0.0, 1.0);
        let e = if c <= 0.0031308 {
            12.92 * c
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        };
        (e * 255.0).round() as u8
    };
    [enc(c.x), enc(c.y), enc(c.z), 255]
}

/// What both pipelines read: clip-from-world, the mesh, the light.
struct Scene<'a> {
    clip: Mat4,
    mesh: &'a Mesh,
    light: Light,
}

impl Scene<'_> {
    #[inline(always)]
    fn vertex(&self, i: u32) -> ([f32; 4], Vec3, Vec3) {
        let (p, n) = (self.mesh.pos[i as usize], self.mesh.nrm[i as usize]);
        ((self.clip * p.extend(1.0)).to_array(), p, n)
    }
}

/// Per-pixel lighting.
struct Phong<'a>(Scene<'a>);
/// Per-vertex lighting.
struct Gouraud<'a>(Scene<'a>);

impl Pipeline for Phong<'_> {
    type Vertex = u32;
    type VsOut = PosNrm;
    type Pixel = [u8; 4];

    #[inline(always)]
    fn vert(&self, &i: &u32) -> ([f32; 4], PosNrm) {
        let (clip, p, n) = self.0.vertex(i);
        (clip, PosNrm(p, n))
    }

    #[inline(always)]
    fn frag(&self, v: &PosNrm) -> [u8; 4] {
        rgba8(self.0.light.shade(v.0, v.1.normalize_or_zero()))
    }
}

impl Pipeline for Gouraud<'_> {
    type Vertex = u32;
    type VsOut = Colour;
    type Pixel = [u8; 4];

    #[inline(always)]
    fn vert(&self, &i: &u32) -> ([f32; 4], Colour) {
        let (clip, p, n) = self.0.vertex(i);
        (clip, Colour(self.0.light.shade(p, n)))
    }

    #[inline(always)]
    fn frag(&self, v: &Colour) -> [u8; 4] {
        rgba8(v.0)
    }
}

const BLACK: [u8; 4] = [0, 0, 0, 255];

/// `warmup + frames` frames, each a clear and one draw call; returns the
/// timed frames' milliseconds.
fn run<P: Pipeline<Vertex = u32, Pixel = [u8; 4]>>(
    pipe: &P,
    idx: &[u32],
    o: &Opts,
    color: &mut Buffer2d<[u8; 4]>,
    depth: &mut Buffer2d<f32>,
) -> Vec<f64> {
    let mut ms = Vec::with_capacity(o.frames);
    for f in 0..o.warmup + o.frames {
        let t0 = Instant::now();
        color.clear(BLACK);
        depth.clear(1.0);
        pipe.draw::<Triangles<'_, Buffer2d<f32>, BackfaceCullingDisabled>, _>(
            idx,
            color,
            Some(depth),
        );
        if f >= o.warmup {
            ms.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    ms
}

fn write_ppm(path: &str, w: usize, h: usize, px: &[[u8; 4]]) -> std::io::Result<()> {
    let mut data = format!("P6\n{w} {h}\n255\n").into_bytes();
    data.extend(px.iter().flat_map(|p| [p[0], p[1], p[2]]));
    std::fs::write(path, data)
}

fn main() {
    let o = options();
    let mesh = load(&o.obj).unwrap_or_else(|e| fail(e));
    let ntri = mesh.idx.len() / 3;
    eprintln!(
        "eucpeer: {}: {} vertices, {ntri} triangles",
        o.obj,
        mesh.pos.len()
    );
    let view = glam::camera::rh::view::look_at_mat4(o.eye, o.target, o.up.normalize());
    let proj = glam::camera::rh::proj::opengl::perspective(
        o.fov.to_radians(),
        o.width as f32 / o.height as f32,
        o.near,
        o.far,
    );
    let clip = proj * view;
    let (w, h) = (o.width, o.height);
    let mut color = Buffer2d::new([w, h], BLACK);
    let mut depth = Buffer2d::new([w, h], 1.0f32);
    let scene = Scene {
        clip,
        mesh: &mesh,
        light: o.light,
    };
    let mut ms = if o.gouraud {
        run(&Gouraud(scene), &mesh.idx, &o, &mut color, &mut depth)
    } else {
        run(&Phong(scene), &mesh.idx, &o, &mut color, &mut depth)
    };
    if let Some(out) = &o.out {
        let px: &[[u8; 4]] = color.as_ref();
        write_ppm(out, w, h, px).unwrap_or_else(|e| fail(format!("cannot write {out}: {e}")));
    }
    ms.sort_by(f64::total_cmp);
    let n = ms.len();
    let median = if n % 2 == 1 {
        ms[n / 2]
    } else {
        0.5 * (ms[n / 2 - 1] + ms[n / 2])
    };
    println!(
        "{{\"renderer\":\"euc 0.5.3\",\"width\":{w},\"height\":{h},\"triangles\":{ntri},\
         \"mode\":\"{}\",\"frame_ms_median\":{median:.4},\"frame_ms_min\":{:.4},\"frames\":{n},\
         \"threads\":1}}",
        if o.gouraud { "gouraud" } else { "phong" },
        ms[0],
    );
}
