//! `shadelab orbit`: where the highlight goes when the light moves.

use std::path::PathBuf;

use anyhow::{anyhow, Result};
use clap::Args;
use shadelab::compare::measure::is_analytic;
use shadelab::compare::orbit::{arc_plane, largest_jump, lit, orbit, Arc, Orbit};
use shadelab::image::ApngWriter;
use shadelab::report::orbit::{anim_frame, AnimPanel, OrbitFigure, Track};
use shadelab::report::plot::{mode_colour, Arrange, Axis, Chart, LabelAt, Plot, Point, Series};
use shadelab::{compare, Image, RenderOptions, Renderer, Shading};

use super::{options, parse_shading, prepare_out_dir, progress_bar, say, scene_line, write_all};
use crate::cli::args::{parse_finite, SceneArgs};

pub(super) const AFTER_HELP: &str = "The light direction sweeps an arc in the plane of the view direction and the scene's\nlight (angle 0: from the eye; ±90°: grazing). Writes DIR/orbit.csv (one row per step,\nmode and object), DIR/orbit.png (the highlight tracks over the reference render, and\nthe highlight error and peak against the light angle) and DIR/orbit-anim.png, an\nanimated PNG of the modes side by side.\n\nExamples:\n  shadelab orbit\n  shadelab orbit --mesh sphere:64x32 --modes gouraud,phong --steps 180\n  shadelab orbit --mesh torus:48x24 --arc-start 0 --arc-end 80 --out torus-orbit";

/// `orbit` options.
#[derive(Debug, Args)]
pub struct OrbitArgs {
    /// Modes to track, comma-separated [default: flat,gouraud,phong,exact,exact-hit; the last two only for analytic meshes]
    #[arg(long, value_name = "MODE,...", value_delimiter = ',', value_parser = parse_shading)]
    pub modes: Option<Vec<Shading>>,
    /// Light directions along the arc
    #[arg(long, default_value_t = 90, value_parser = clap::value_parser!(u32).range(2..=3600))]
    pub steps: u32,
    /// First angle of the arc, degrees from the view direction toward the light
    #[arg(long, value_name = "DEG", default_value_t = -90.0, value_parser = parse_finite, allow_hyphen_values = true)]
    pub arc_start: f64,
    /// Last angle of the arc, degrees
    #[arg(long, value_name = "DEG", default_value_t = 90.0, value_parser = parse_finite, allow_hyphen_values = true)]
    pub arc_end: f64,
    /// Output folder (created if missing)
    #[arg(long, value_name = "DIR", default_value = "orbit")]
    pub out: PathBuf,
    /// Largest side of a panel in the animation, in pixels (renders are downscaled to fit)
    #[arg(long, value_name = "PX", default_value_t = 256, value_parser = clap::value_parser!(u32).range(16..=2048))]
    pub anim_size: u32,
    /// Time each animation frame is shown, in milliseconds
    #[arg(long, value_name = "MS", default_value_t = 80, value_parser = clap::value_parser!(u16).range(10..=10000))]
    pub delay: u16,
    /// Worker threads (0 = one per core)
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// No progress bar
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub scene: SceneArgs,
}

/// Per mode: the largest distance from the reference, the largest
/// step-to-step jump, the smallest peak ratio and the steps where the
/// highlight is lost, over every object.
struct ModeStats {
    max_px: f64,
    jump: f64,
    min_peak: f64,
    lost: usize,
}

fn stats(o: &Orbit, m: usize) -> ModeStats {
    let mut s = ModeStats {
        max_px: 0.0,
        jump: 0.0,
        min_peak: f64::INFINITY,
        lost: 0,
    };
    for k in 0..o.objects() {
        for (px, peak) in o.errors(m, k) {
            if let Some(d) = px {
                s.max_px = s.max_px.max(d);
            }
            if let Some(p) = peak {
                s.min_peak = s.min_peak.min(p);
                if px.is_none() {
                    s.lost += 1;
                }
            }
        }
        s.jump = s.jump.max(largest_jump(&o.track(m, k)));
    }
    s
}

fn chart(
    o: &Orbit,
    caption: &str,
    y: &str,
    pick: impl Fn((Option<f64>, Option<f64>)) -> Option<f64>,
) -> Chart {
    let mut series = Vec::new();
    for (mi, m) in o.modes.iter().enumerate() {
        for k in 0..o.objects() {
            let pts = o
                .steps
                .iter()
                .zip(o.errors(mi, k))
                .filter_map(|(s, e)| {
                    pick(e).map(|v| Point {
                        x: s.angle_deg,
                        y: v,
                        label: None,
                    })
                })
                .collect();
            series.push(Series {
                name: if o.objects() > 1 {
                    format!("{m} (object {})", k + 1)
                } else {
                    m.to_string()
                },
                colour: mode_colour(m.name()),
                points: pts,
                line: true,
                markers: false,
                label_at: LabelAt::UpRight,
            });
        }
    }
    Chart {
        caption: caption.into(),
        x: Axis {
            label: "light angle from the view direction (degrees)".into(),
            log: false,
        },
        y: Axis {
            label: y.into(),
            log: false,
        },
        series,
        front: None,
        levels: Vec::new(),
        // The panels beside the charts name the colours.
        legend: false,
    }
}

pub(super) fn run(a: OrbitArgs) -> Result<()> {
    let built = a.scene.build()?;
    let scene = &built.scene;
    let modes: Vec<Shading> = match &a.modes {
        Some(m) => m.clone(),
        None => compare::default_modes(scene)
            .into_iter()
            .filter(|&m| m != Shading::Reference)
            .collect(),
    };
    if modes.contains(&Shading::Reference) {
        return Err(anyhow!(
            "--modes: `reference` is what the modes are tracked against, not a mode to track"
        ));
    }
    compare::check_modes(scene, &modes)?;
    let arc = Arc {
        start_deg: a.arc_start,
        end_deg: a.arc_end,
        steps: a.steps,
    };
    arc.validate()?;
    prepare_out_dir(&a.out)?;
    let base = options(&built, Shading::Phong, a.threads);
    let bar = progress_bar(a.quiet, "orbit");
    let steps = a.steps as usize;
    bar.set_length(2 * steps as u64);
    bar.set_message("highlights");
    let o = orbit(scene, &modes, &base, arc, |done, _| {
        bar.set_position(done as u64)
    })?;

    // The animation: every mode and the reference at every step.
    let (view, side) = arc_plane(scene)?;
    let original = scene
        .lights
        .iter()
        .find_map(|l| match l {
            shadelab::Light::Directional { direction, .. } => Some(direction.normalize()),
            shadelab::Light::Point { .. } => None,
        })
        .map(|l| l.dot(side).atan2(l.dot(view)).to_degrees());
    let background_step = (0..a.steps)
        .min_by(|&i, &j| {
            let d = |s: u32| (arc.angle(s) - original.unwrap_or(0.0)).abs();
            d(i).total_cmp(&d(j))
        })
        .unwrap_or(0);
    bar.set_message("animation");
    let mut renderer = Renderer::new();
    let mut shown: Vec<Shading> = o.modes.clone();
    shown.push(o.reference);
    let mut anim: Option<ApngWriter> = None;
    let mut background = Image::new(0, 0);
    let mut images: Vec<Image> = vec![Image::new(0, 0); shown.len()];
    for s in &o.steps {
        let lit_scene = lit(scene, s.light);
        for (img, &m) in images.iter_mut().zip(&shown) {
            renderer.render_into(&lit_scene, &RenderOptions { shading: m, ..base }, img)?;
        }
        let truth = s.reference.first().copied().flatten().map(|h| h.centroid);
        let panels: Vec<AnimPanel> = shown
            .iter()
            .zip(&images)
            .enumerate()
            .map(|(i, (m, img))| AnimPanel {
                name: if i == o.modes.len() && o.reference == Shading::Phong {
                    "phong (reference)"
                } else {
                    m.name()
                },
                colour: mode_colour(m.name()),
                image: img,
                own: if i < o.modes.len() {
                    s.modes[i].first().copied().flatten().map(|h| h.centroid)
                } else {
                    None
                },
                truth,
            })
            .collect();
        let caption = format!(
            "light at {:+.1}° from the view direction (step {} of {}); cross: the reference's highlight; ring: the mode's",
            s.angle_deg,
            s.step + 1,
            a.steps
        );
        let frame = anim_frame(&panels, &caption, a.anim_size)?;
        let writer = match &mut anim {
            Some(w) => w,
            None => anim.insert(ApngWriter::new(
                frame.width(),
                frame.height(),
                a.steps,
                a.delay,
            )?),
        };
        writer.push(&frame)?;
        if s.step == background_step {
            background = images[images.len() - 1].clone();
        }
        bar.set_position((steps + s.step as usize + 1) as u64);
    }
    bar.finish_and_clear();
    let anim = anim.ok_or_else(|| anyhow!("no steps"))?.finish()?;

    // The figure: one panel per mode.
    let mut tracks = Vec::new();
    for (mi, m) in o.modes.iter().enumerate() {
        for k in 0..o.objects() {
            tracks.push(Track {
                name: m.to_string(),
                colour: mode_colour(m.name()),
                points: o.track(mi, k),
                dashed: false,
            });
        }
    }
    let reference_tracks: Vec<Track> = (0..o.objects())
        .map(|k| Track {
            name: "reference".into(),
            colour: [255, 255, 255],
            points: o.reference_track(k),
            dashed: true,
        })
        .collect();
    let label = SceneArgs::mesh_label(&built);
    let reference_jump = (0..o.objects())
        .map(|k| largest_jump(&o.reference_track(k)))
        .fold(0.0, f64::max);
    let mut lines = Vec::new();
    for (mi, m) in o.modes.iter().enumerate() {
        let st = stats(&o, mi);
        lines.push(format!(
            "{m}: highlight within {:.2} px of the reference's, largest step-to-step jump {:.2} px (reference {:.2} px), peak ≥ {:.2}, lost at {} of {} steps",
            st.max_px,
            st.jump,
            reference_jump,
            if st.min_peak.is_finite() { st.min_peak } else { 0.0 },
            st.lost,
            a.steps
        ));
    }
    let fig = OrbitFigure {
        title: format!("shadelab orbit: {label} at {}x{}", built.width, built.height),
        subtitle: vec![
            format!(
                "The light moves from {:+}° to {:+}° in {} steps, in the plane of the view direction and the scene's light. Left: each mode's highlight centroid at every step, one dot per step (where the dots cluster and leave gaps, the highlight jumps), over the reference render at {:+.1}°.",
                arc.start_deg, arc.end_deg, arc.steps, arc.angle(background_step)
            ),
        ],
        background,
        reference: reference_tracks,
        modes: tracks,
        charts: Plot {
            title: String::new(),
            subtitle: Vec::new(),
            charts: vec![
                chart(&o, "Highlight error", "distance from the reference's (px)", |e| e.0),
                chart(&o, "Highlight peak", "mode's peak / reference's", |e| e.1),
            ],
            arrange: Arrange::Column,
            notes: Vec::new(),
        },
        notes: {
            let mut n = lines.clone();
            n.push(format!("Scene: {}.", scene_line(&built, &label)));
            n.push("Highlights are found in specular-only renders: the intensity-weighted centroid of the pixels within 3/4 of the peak. Gaps in a track: the highlight is lost (no specular light at all).".into());
            n
        },
    };
    let figure = fig.draw()?.to_png()?;
    write_all(&[
        (a.out.join("orbit.csv"), o.to_csv().into_bytes()),
        (a.out.join("orbit.png"), figure),
        (a.out.join("orbit-anim.png"), anim),
    ])?;
    say(format_args!(
        "orbit: {} steps from {:+}° to {:+}°, {} mode(s) against {} -> {}",
        a.steps,
        arc.start_deg,
        arc.end_deg,
        o.modes.len(),
        if is_analytic(scene) {
            "the analytic reference"
        } else {
            "phong"
        },
        a.out.join("orbit{.csv,.png,-anim.png}").display()
    ))?;
    for l in lines {
        say(format_args!("  {l}"))?;
    }
    Ok(())
}
