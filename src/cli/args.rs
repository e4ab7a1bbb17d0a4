//! Flags shared by the subcommands: which volume, which camera, which method.

use std::path::PathBuf;

use anyhow::{bail, Context as _, Result};
use glam::Vec3;

use super::parse_triple;
use crate::render::{Camera, Light, Method, Normals, RangeTest, RenderSettings};
use crate::volume::builtin::Builtin;
use crate::volume::raw::Endian;
use crate::volume::stats::summarize;
use crate::volume::{load_file, RawOptions, Volume, VoxelType};

/// Flags that choose the volume: a file (with options for raw files) or a built-in.
#[derive(clap::Args, Debug, Clone)]
pub struct VolumeArgs {
    /// A volume file: .nrrd/.nhdr, .nii/.nii.gz, or raw (dims and type from --dims/--type
    /// or a NAME_XxYxZ_TYPE.raw name).
    #[arg(long, conflicts_with = "builtin")]
    pub volume: Option<PathBuf>,
    /// How to read a raw file.
    #[command(flatten)]
    pub raw: RawFileArgs,
    /// A built-in volume: sphere, marschner-lobb, bucky, torus.
    #[arg(long)]
    pub builtin: Option<String>,
}

/// How to read a raw file, and a spacing that overrides any file's.
#[derive(clap::Args, Debug, Clone)]
pub struct RawFileArgs {
    /// Dimensions X,Y,Z of a raw file.
    #[arg(long)]
    pub dims: Option<String>,
    /// Voxel type of a raw file: u8, u16, i16, f32.
    #[arg(long = "type")]
    pub voxel_type: Option<String>,
    /// Byte order of a raw file: little or big.
    #[arg(long, default_value = "little")]
    pub endian: String,
    /// Voxel spacing X,Y,Z (default: the file's, or 1,1,1).
    #[arg(long)]
    pub spacing: Option<String>,
}

impl RawFileArgs {
    /// Parses the raw-file flags into `RawOptions`.
    pub fn raw_options(&self) -> Result<RawOptions> {
        let endian = match self.endian.as_str() {
            "little" => Endian::Little,
            "big" => Endian::Big,
            other => bail!("--endian '{other}': expected little or big"),
        };
        Ok(RawOptions {
            dims: self.dims.as_deref().map(parse_dims).transpose()?,
            voxel_type: self
                .voxel_type
                .as_deref()
                .map(VoxelType::parse)
                .transpose()?,
            endian,
            spacing: self
                .spacing
                .as_deref()
                .map(parse_triple)
                .transpose()
                .context("--spacing")?,
        })
    }
}

impl VolumeArgs {
    /// The volume and an iso value that suits it.
    pub fn load(&self) -> Result<(Volume, f32)> {
        if let Some(path) = &self.volume {
            let options = self.raw.raw_options()?;
            let volume = load_file(path, &options)?;
            let iso = summarize(&volume, 16).suggested_iso as f32;
            return Ok((volume, iso));
        }
        let builtin = Builtin::parse(self.builtin.as_deref().unwrap_or("bucky"))?;
        Ok((builtin.volume(), builtin.default_iso()))
    }
}

fn parse_dims(text: &str) -> Result<[u32; 3]> {
    let parts: Vec<&str> = text.split([',', 'x']).map(str::trim).collect();
    if parts.len() != 3 {
        bail!("--dims '{text}': expected X,Y,Z");
    }
    let mut dims = [0u32; 3];
    for (d, p) in dims.iter_mut().zip(parts) {
        *d = p
            .parse()
            .with_context(|| format!("--dims '{text}': '{p}' is not a whole number"))?;
        if *d == 0 {
            bail!("--dims '{text}': a dimension is zero");
        }
    }
    Ok(dims)
}

/// Flags that place the camera.
#[derive(clap::Args, Debug, Clone)]
pub struct CameraArgs {
    /// Eye position x,y,z (world units); default: framing the whole volume.
    #[arg(long)]
    pub eye: Option<String>,
    /// Point looked at x,y,z; default: the volume's center.
    #[arg(long = "look-at")]
    pub look_at: Option<String>,
    /// Up vector x,y,z.
    #[arg(long, default_value = "0,0,1")]
    pub up: String,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 40.0)]
    pub fov: f32,
}

impl CameraArgs {
    /// Builds the camera; `--eye` and `--look-at` default to an orbit view framing a
    /// volume of `extent` (world units).
    pub fn camera(&self, extent: [f32; 3]) -> Result<Camera> {
        let framing = Camera::orbit(extent, -60.0, 25.0, self.fov);
        let eye = self
            .eye
            .as_deref()
            .map(parse_triple)
            .transpose()
            .context("--eye")?;
        let look_at = self
            .look_at
            .as_deref()
            .map(parse_triple)
            .transpose()
            .context("--look-at")?;
        let up = parse_triple(&self.up).context("--up")?;
        Ok(Camera {
            eye: eye.map_or(framing.eye, Vec3::from),
            look_at: look_at.map_or(framing.look_at, Vec3::from),
            up: Vec3::from(up),
            fov_y_deg: self.fov,
        })
    }
}

/// Flags for the render settings: iso, method, normals, shading and image size.
#[derive(clap::Args, Debug, Clone)]
pub struct ShadingArgs {
    /// Iso value in data units (0-255 for 8-bit data); default: the volume's suggestion.
    #[arg(long)]
    pub iso: Option<f32>,
    /// Intersection method: midpoint, neubauer, neubauer-soft, parker.
    #[arg(long, default_value = "neubauer")]
    pub method: String,
    /// Refinement steps of Neubauer's and Parker's methods.
    #[arg(long, default_value_t = 6)]
    pub bisections: u32,
    /// Normals: central2, central4, gradient.
    #[arg(long, default_value = "central2")]
    pub normals: String,
    /// Per-cell range test: corners or entry-exit (the paper's).
    #[arg(long = "range-test", default_value = "corners")]
    pub range_test: String,
    /// Empty-space skipping: on or off.
    #[arg(long, default_value = "on")]
    pub skipping: String,
    /// Stop refining once |f - iso| is at most this (data units).
    #[arg(long, default_value_t = 0.0)]
    pub tolerance: f32,
    /// Light direction x,y,z (towards the light), or "headlight".
    #[arg(long, default_value = "headlight")]
    pub light: String,
    /// Workgroup shape WxH of the ray-cast kernel.
    #[arg(long, default_value = "8x8")]
    pub workgroup: String,
    /// Diffuse colour r,g,b in 0..=1.
    #[arg(long, default_value = "0.85,0.72,0.45")]
    pub diffuse: String,
    /// Specular colour r,g,b in 0..=1.
    #[arg(long, default_value = "0.35,0.35,0.35")]
    pub specular: String,
    /// Ambient fraction of the diffuse colour, in 0..=1.
    #[arg(long, default_value_t = 0.15)]
    pub ambient: f32,
    /// Phong shininess exponent.
    #[arg(long, default_value_t = 32.0)]
    pub shininess: f32,
    /// Background r,g,b,a in 0..=1.
    #[arg(long, default_value = "0.08,0.09,0.11,1")]
    pub background: String,
    /// Finish Parker's bisection with a secant step.
    #[arg(long = "secant-finish")]
    pub secant_finish: bool,
    /// Step of the central-difference normals, in voxels.
    #[arg(long = "normal-step", default_value_t = 1.0)]
    pub normal_step: f32,
    /// Image width in pixels.
    #[arg(long, default_value_t = 500)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 500)]
    pub height: u32,
}

impl ShadingArgs {
    /// Parses and validates the render settings; `default_iso` is used when `--iso` is not given.
    pub fn settings(&self, default_iso: f32) -> Result<RenderSettings> {
        let light = if self.light == "headlight" {
            Light::Headlight
        } else {
            Light::Direction(parse_triple(&self.light).context("--light")?)
        };
        let settings = RenderSettings {
            width: self.width,
            height: self.height,
            iso: self.iso.unwrap_or(default_iso),
            method: Method::parse(&self.method)?,
            bisections: self.bisections,
            normals: Normals::parse(&self.normals)?,
            range_test: match self.range_test.as_str() {
                "corners" => RangeTest::Corners,
                "entry-exit" => RangeTest::EntryExit,
                other => bail!("--range-test '{other}': expected corners or entry-exit"),
            },
            skipping: parse_switch(&self.skipping).context("--skipping")?,
            tolerance: self.tolerance,
            light,
            workgroup: parse_pair(&self.workgroup).context("--workgroup")?,
            diffuse: unit_colour(&parse_triple(&self.diffuse).context("--diffuse")?)
                .context("--diffuse")?,
            specular: unit_colour(&parse_triple(&self.specular).context("--specular")?)
                .context("--specular")?,
            ambient: self.ambient,
            shininess: self.shininess,
            background: parse_background(&self.background)?,
            secant_finish: self.secant_finish,
            normal_step: self.normal_step,
            ..RenderSettings::default()
        };
        settings.validate()?;
        Ok(settings)
    }
}

/// Parses an on/off switch: on, true or 1, or off, false or 0.
pub fn parse_switch(text: &str) -> Result<bool> {
    match text {
        "on" | "true" | "1" => Ok(true),
        "off" | "false" | "0" => Ok(false),
        other => bail!("'{other}': expected on or off"),
    }
}

/// Warns when no cell of the volume contains the iso value.
pub fn warn_if_iso_outside(volume: &Volume, iso: f32) {
    let (lo, hi) = volume.value_range();
    if f64::from(iso) < lo || f64::from(iso) > hi {
        eprintln!(
            "warning: iso {iso} is outside the volume's range [{lo}, {hi}]: no surface can be hit"
        );
    }
}

/// Parses `"WxH"`.
pub fn parse_pair(text: &str) -> Result<[u32; 2]> {
    let (a, b) = text
        .split_once('x')
        .with_context(|| format!("'{text}': expected WxH"))?;
    let a: u32 = a
        .trim()
        .parse()
        .with_context(|| format!("'{text}': expected WxH"))?;
    let b: u32 = b
        .trim()
        .parse()
        .with_context(|| format!("'{text}': expected WxH"))?;
    Ok([a, b])
}

fn unit_colour(c: &[f32; 3]) -> Result<[f32; 3]> {
    if c.iter().any(|v| !(0.0..=1.0).contains(v)) {
        bail!("colour {c:?} must have components in [0, 1]");
    }
    Ok(*c)
}

fn parse_background(text: &str) -> Result<[f32; 4]> {
    let parts: Vec<f32> = text
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<std::result::Result<_, _>>()
        .with_context(|| format!("--background '{text}' is not r,g,b,a"))?;
    let rgba: [f32; 4] = parts
        .try_into()
        .map_err(|_| anyhow::anyhow!("--background '{text}' needs four numbers r,g,b,a"))?;
    if rgba.iter().any(|v| !(0.0..=1.0).contains(v)) {
        bail!("--background {rgba:?} must have components in [0, 1]");
    }
    Ok(rgba)
}
