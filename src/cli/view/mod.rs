//! `isocast view` (feature `view`): a window onto a volume, drawn by a host application
//! built on isocast's public embedding API only (`Context::from_raw`,
//! `Renderer::record_with_ray_limit`, `DepthCompositor`), the way a user's application
//! would, with its own swapchain, render passes, geometry (the volume's box and axes) and
//! depth buffer, composited with the isosurface by depth both ways.
//!
//! Scripted runs (`--frames`, `--camera-path`, `--resize`, `--screenshot`) draw a fixed
//! sequence through the swapchain and save the last presented image, for tests.
//! It does not load volumes or parse settings of its own: `isocast render`'s flags do.

mod app;
pub mod camera;
mod frames;
mod gpu;
pub mod scene;
mod screenshot;
mod swapchain;
mod viewer;

use crate::cli::stdout::sayln;
use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};

pub use camera::{CameraPath, OrbitCamera};

use crate::cli::{OutputPolicy, ShadingArgs, Switch, VolumeArgs};

/// One scheduled resize of `--resize`: at frame `frame`, ask for `width`×`height`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Resize {
    /// The frame (from 0) before which the window asks for the size.
    pub frame: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// `FRAME:WxH[,FRAME:WxH…]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResizeSchedule(
    /// The resizes in the order given.
    pub Vec<Resize>,
);

impl std::str::FromStr for ResizeSchedule {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        s.split(',')
            .map(str::trim)
            .filter(|r| !r.is_empty())
            .map(|r| {
                let bad = || format!("resize \"{r}\" is not FRAME:WIDTHxHEIGHT");
                let (frame, size) = r.split_once(':').ok_or_else(bad)?;
                let (w, h) = size.split_once(['x', 'X']).ok_or_else(bad)?;
                let number = |n: &str| n.trim().parse::<u32>().map_err(|_| bad());
                let (width, height) = (number(w)?, number(h)?);
                if width == 0 || height == 0 {
                    return Err(format!("resize \"{r}\" has a zero side"));
                }
                Ok(Resize {
                    frame: number(frame)?,
                    width,
                    height,
                })
            })
            .collect::<std::result::Result<Vec<_>, _>>()
            .map(ResizeSchedule)
    }
}

/// `A:B`: the iso value moves from A to B over a scripted run's frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IsoPath {
    /// The first frame's iso value (data units).
    pub from: f32,
    /// The last frame's iso value.
    pub to: f32,
}

impl IsoPath {
    /// The iso value of frame `frame` of `frames` (linear; the first frame's with one).
    pub fn at(&self, frame: u32, frames: u32) -> f32 {
        let t = if frames > 1 {
            f64::from(frame) / f64::from(frames - 1)
        } else {
            0.0
        };
        (f64::from(self.from) + (f64::from(self.to) - f64::from(self.from)) * t) as f32
    }
}

impl std::str::FromStr for IsoPath {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("iso path \"{s}\" is not FROM:TO (two finite numbers)");
        let (from, to) = s.split_once(':').ok_or_else(bad)?;
        let number = |n: &str| {
            n.trim()
                .parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(bad)
        };
        Ok(Self {
            from: number(from)?,
            to: number(to)?,
        })
    }
}

/// `--series-levels`: [`StepLevels`](crate::render::StepLevels) on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SeriesLevels {
    /// Bounds of every step, computed once.
    Union,
    /// Each step's own.
    PerStep,
}

impl From<SeriesLevels> for crate::render::StepLevels {
    fn from(levels: SeriesLevels) -> Self {
        match levels {
            SeriesLevels::Union => Self::Union,
            SeriesLevels::PerStep => Self::PerStep,
        }
    }
}

/// Options of `isocast view`.
#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// A volume file (as `--volume`).
    #[arg(conflicts_with_all = ["volume", "builtin"])]
    pub file: Option<PathBuf>,
    /// Which volume to load.
    #[command(flatten)]
    pub volume: VolumeArgs,
    /// Iso value, method, shading; --width and --height are the window's initial size.
    #[command(flatten)]
    pub shading: ShadingArgs,
    /// Also draw the two demonstration quads through the volume's centre (one stops the
    /// rays, one is depth-tested against the isosurface).
    #[arg(long)]
    pub quads: bool,
    /// Scripted run: draw this many frames, then close.
    #[arg(long)]
    pub frames: Option<u32>,
    /// Scripted camera: keyframes AZ,EL or AZ,EL,ZOOM separated by ';' spread over --frames
    /// (azimuth about +z and elevation in degrees, zoom on the framing distance).
    #[arg(long = "camera-path", requires = "frames", allow_hyphen_values = true)]
    pub camera_path: Option<CameraPath>,
    /// Scripted resizes FRAME:WxH, comma-separated: before that frame, ask for that window size.
    #[arg(long, requires = "frames")]
    pub resize: Option<ResizeSchedule>,
    /// Scripted iso drag FROM:TO: the iso value moves linearly over --frames, a new value
    /// every frame (not with --surface).
    #[arg(
        long = "iso-path",
        requires = "frames",
        allow_hyphen_values = true,
        conflicts_with = "surfaces"
    )]
    pub iso_path: Option<IsoPath>,
    /// Write each scripted frame's times as CSV: frame, iso, step (of a series), draw_ms (the host's draw call,
    /// waits included), interval_ms (since the previous frame was presented), gpu_ms (its
    /// ray cast; empty for the last frames in flight).
    #[arg(long = "frame-times", requires = "frames")]
    pub frame_times: Option<PathBuf>,
    /// The step of a time series to show first (from 0; a 4D file, a file sequence
    /// 'step_*.nrrd' or a multi-phase DICOM series). A series plays from there: space
    /// plays and pauses, the left and right arrows step back and forward (scripted runs:
    /// a step per frame).
    #[arg(long, value_name = "T")]
    pub time: Option<usize>,
    /// Steps per second while a series plays (default: a step every frame drawn).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Open a series paused.
    #[arg(long)]
    pub paused: bool,
    /// The min/max levels a series is rendered with: union (bounds of every step, computed
    /// once; a step change replaces the samples) or per-step (each step uploaded with its
    /// own levels and skipping structures). Frames are exact either way.
    #[arg(long = "series-levels", value_enum, default_value_t = SeriesLevels::Union)]
    pub series_levels: SeriesLevels,
    /// Read the next step of a series on a worker thread while one is drawn.
    #[arg(long = "read-ahead", value_enum, default_value_t = Switch::On)]
    pub read_ahead: Switch,
    /// Save the last frame's presented image as a PNG (with --frames).
    #[arg(long, requires = "frames")]
    pub screenshot: Option<PathBuf>,
    /// Overwrite an existing screenshot.
    #[arg(long)]
    pub force: bool,
}

/// Runs `isocast view`.
pub fn run(args: ViewArgs) -> Result<()> {
    if args.frames == Some(0) {
        bail!("--frames needs at least 1 frame");
    }
    if let Some(path) = &args.screenshot {
        if !path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"))
        {
            bail!("--screenshot {} must be a .png", path.display());
        }
        OutputPolicy { force: args.force }.check(std::slice::from_ref(path))?;
    }
    if let Some(path) = &args.frame_times {
        OutputPolicy { force: args.force }.check(std::slice::from_ref(path))?;
    }
    let mut volume_args = args.volume.clone();
    if let Some(file) = &args.file {
        volume_args.volume = Some(file.clone());
    }
    if args.fps.is_some_and(|f| !(f.is_finite() && f > 0.0)) {
        bail!("--fps must be a positive number of steps per second");
    }
    let is_series = args.time.is_some()
        || volume_args
            .volume
            .as_deref()
            .is_some_and(crate::cli::series::is_pattern)
        || volume_args
            .volume
            .as_deref()
            .is_some_and(crate::cli::series::is_4d_file);
    let (volume, default_iso, series) = if is_series {
        let series = volume_args.load_series()?;
        let start = args.time.unwrap_or(0);
        if start >= series.len() {
            bail!(
                "--time {start} is past the last step ({} steps: 0 to {})",
                series.len(),
                series.len() - 1
            );
        }
        let volume = crate::render::series::read_step(&series, start)?;
        (
            volume,
            crate::cli::args::DefaultIso::NONE,
            Some((series, start)),
        )
    } else {
        let (volume, default_iso) = volume_args.load()?;
        (volume, default_iso, None)
    };
    let settings = args.shading.settings(|| default_iso.for_volume(&volume))?;
    let outcome = app::run(app::Options {
        volume,
        settings,
        quads: args.quads,
        frames: args.frames,
        camera_path: args.camera_path,
        iso_path: args.iso_path,
        resizes: args.resize.map(|r| r.0).unwrap_or_default(),
        series: series.map(|(series, start)| {
            let mut player = crate::render::SeriesPlayer::new(series, volume_args.volume_options());
            player.set_levels(args.series_levels.into());
            player.set_overlap(args.read_ahead == Switch::On);
            app::Playback {
                player,
                start,
                fps: args.fps,
                playing: !args.paused,
            }
        }),
    });
    let messages = gpu::validation_messages();
    let outcome = outcome?;
    if !messages.is_empty() {
        bail!(
            "{} validation message(s); the first: {}",
            messages.len(),
            messages[0]
        );
    }
    if args.frames.is_some() {
        let times = &outcome.gpu_times;
        let ms = |d: &std::time::Duration| d.as_secs_f64() * 1e3;
        let mean = times.iter().map(ms).sum::<f64>() / times.len().max(1) as f64;
        let median = {
            let mut v: Vec<f64> = times.iter().map(ms).collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
        };
        sayln!(
            "drew {} frames on {}; ray cast GPU time over {} frames: mean {mean:.2} ms, median {median:.2} ms",
            outcome.frames,
            outcome.device,
            times.len()
        )?;
    }
    if let Some(path) = &args.frame_times {
        write_frame_times(path, &outcome.frame_times)?;
        let draws: Vec<f64> = outcome.frame_times.iter().map(|f| f.draw_ms).collect();
        let [median, p95] = [0.5, 0.95].map(|q| quantile(&draws, q));
        sayln!(
            "wrote {}: draw time median {median:.2} ms, p95 {p95:.2} ms over {} frames",
            path.display(),
            draws.len()
        )?;
    }
    if let (Some(path), Some(shot)) = (&args.screenshot, outcome.screenshot) {
        let image = image::RgbaImage::from_raw(shot.width, shot.height, shot.rgba)
            .context("the screenshot's size")?;
        crate::cli::write_atomically(path, |temp| {
            image
                .save_with_format(temp, image::ImageFormat::Png)
                .with_context(|| format!("writing {}", path.display()))
        })?;
        sayln!("wrote {} ({}x{})", path.display(), shot.width, shot.height)?;
    }
    Ok(())
}

/// The `q` quantile (nearest rank) of `values`; NaN for none.
fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}

fn write_frame_times(path: &std::path::Path, frames: &[app::FrameTime]) -> Result<()> {
    let mut csv = String::from("frame,iso,step,draw_ms,interval_ms,gpu_ms\n");
    for (i, f) in frames.iter().enumerate() {
        let optional = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.3}"));
        csv.push_str(&format!(
            "{i},{},{},{:.3},{},{}\n",
            f.iso,
            f.step.map_or(String::new(), |t| t.to_string()),
            f.draw_ms,
            optional(f.interval_ms),
            optional(f.gpu_ms)
        ));
    }
    crate::cli::write_atomically(path, |temp| {
        std::fs::write(temp, &csv).with_context(|| format!("writing {}", path.display()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_paths_parse_and_interpolate() {
        let path: IsoPath = "-10:30".parse().unwrap();
        assert_eq!(
            (path.at(0, 5), path.at(2, 5), path.at(4, 5)),
            (-10.0, 10.0, 30.0)
        );
        assert_eq!(path.at(0, 1), -10.0);
        for bad in ["10", "a:1", "1:inf", "1:NaN", ""] {
            assert!(bad.parse::<IsoPath>().is_err(), "{bad}");
        }
    }

    #[test]
    fn quantiles_take_the_nearest_rank() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(quantile(&v, 0.5), 10.0);
        assert_eq!(quantile(&v, 0.95), 19.0);
        assert!(quantile(&[], 0.5).is_nan());
    }
}
