//! Flags shared by the subcommands: which volume, which camera, which method.
//!
//! Every default comes from the library (`RenderSettings::default()`, `Camera::framing`,
//! `Endian::default()`), and every enum is parsed by clap through `ValueEnum`, so a
//! setting's name and default are written once, where the setting is declared.

use std::path::PathBuf;

use anyhow::Result;

use crate::render::{
    Camera, Clip, ClipPlane, Filter, Method, Normals, RangeTest, RenderSettings, Surface, Surfaces,
};
use crate::volume::builtin::Builtin;
use crate::volume::raw::Endian;
use crate::volume::stats::summarize;
use crate::volume::{load, RawOptions, Volume, VoxelType};

use super::values::parse_unit_colour;
pub use super::values::{
    CropArg, LightArg, Pair, PixelArg, PlaneArg, Rgba, SurfaceArg, Switch, Triple,
};

/// Flags that choose the volume: a file (with options for raw files) or a built-in.
#[derive(clap::Args, Debug, Clone)]
pub struct VolumeArgs {
    /// A volume file: .nrrd/.nhdr, .nii/.nii.gz, .mhd/.mha, DICOM (a folder, a DICOMDIR
    /// or a .dcm file), or raw (dims and type from --dims/--type or a NAME_XxYxZ_TYPE.raw
    /// name).
    #[arg(long, conflicts_with = "builtin")]
    pub volume: Option<PathBuf>,
    /// How to read a raw file.
    #[command(flatten)]
    pub raw: RawFileArgs,
    /// A built-in volume: sphere, marschner-lobb (ml), bucky (c60), torus [default: bucky].
    #[arg(long, value_parser = parse_builtin)]
    pub builtin: Option<Builtin>,
    /// The DICOM Series Instance UID to read where --volume holds several series.
    #[arg(long)]
    pub series: Option<String>,
    /// Render in the file's world (patient) coordinates, or in index space.
    #[arg(long, value_enum, default_value_t = WorldArg::default())]
    pub world: WorldArg,
    /// Store the volume on the GPU as bricks of N cells per edge (a power of two, at
    /// least 4) even where it fits one 3D image; by default bricks are used only beyond
    /// the device's image and allocation limits.
    #[arg(long = "brick-cells", value_name = "N")]
    pub brick_cells: Option<u32>,
}

/// How to read a raw file, and a spacing that overrides any file's.
#[derive(clap::Args, Debug, Clone)]
pub struct RawFileArgs {
    /// Dimensions X,Y,Z (or XxYxZ) of a raw file.
    #[arg(long, value_parser = parse_dims)]
    pub dims: Option<[u32; 3]>,
    /// Voxel type of a raw file: u8, u16, i16, f32 (or uint8, short, float, ...).
    #[arg(long = "type", value_parser = parse_voxel_type)]
    pub voxel_type: Option<VoxelType>,
    /// Byte order of a raw file.
    #[arg(long, value_enum, default_value_t = Endian::default())]
    pub endian: Endian,
    /// Voxel spacing X,Y,Z (default: the file's, or 1,1,1).
    #[arg(long)]
    pub spacing: Option<Triple>,
    /// Read the samples of a raw file or raw NRRD from the file while uploading, brick by
    /// brick, instead of into memory first (always for data of 1 GiB or more).
    #[arg(long)]
    pub stream: bool,
}

impl RawFileArgs {
    /// The raw-file flags as `RawOptions`.
    pub fn raw_options(&self) -> RawOptions {
        RawOptions {
            dims: self.dims,
            voxel_type: self.voxel_type,
            endian: self.endian,
            spacing: self.spacing.map(|t| t.0),
            stream: self.stream,
        }
    }
}

impl VolumeArgs {
    /// What the upload builds (`--brick-cells`).
    pub fn volume_options(&self) -> crate::render::VolumeOptions {
        crate::render::VolumeOptions {
            brick_cells: self.brick_cells,
            ..Default::default()
        }
    }

    /// The volume and an iso value that suits it: a built-in's own, or the Otsu threshold
    /// of a file's histogram, computed (one pass over the samples) only when called for.
    pub fn load(&self) -> Result<(Volume, DefaultIso)> {
        if let Some(path) = &self.volume {
            let mut volume = load(path, &self.raw.raw_options(), self.series.as_deref())?;
            if self.world == WorldArg::Index {
                volume.use_index_space();
            }
            return Ok((volume, DefaultIso(None)));
        }
        let builtin = self.builtin.unwrap_or(Builtin::Bucky);
        Ok((builtin.volume(), DefaultIso(Some(builtin.default_iso()))))
    }
}

/// The iso value a volume is rendered at without `--iso`: known, or suggested from its
/// histogram when asked for.
#[derive(Clone, Copy, Debug)]
pub struct DefaultIso(Option<f32>);

impl DefaultIso {
    /// No known value: the histogram's suggestion.
    pub const NONE: Self = Self(None);

    /// The value for `volume` (the one it came with from [`VolumeArgs::load`]).
    pub fn for_volume(self, volume: &Volume) -> f32 {
        self.0
            .unwrap_or_else(|| summarize(volume, 16).suggested_iso as f32)
    }
}

fn parse_builtin(text: &str) -> Result<Builtin, String> {
    Builtin::parse(text).map_err(|e| e.to_string())
}

fn parse_voxel_type(text: &str) -> Result<VoxelType, String> {
    VoxelType::parse(text).map_err(|e| e.to_string())
}

fn parse_dims(text: &str) -> Result<[u32; 3], String> {
    let parts: Vec<&str> = text.split([',', 'x']).map(str::trim).collect();
    if parts.len() != 3 {
        return Err("expected X,Y,Z".into());
    }
    let mut dims = [0u32; 3];
    for (d, p) in dims.iter_mut().zip(parts) {
        *d = p
            .parse()
            .map_err(|_| format!("'{p}' is not a whole number"))?;
        if *d == 0 {
            return Err("a dimension is zero".into());
        }
    }
    Ok(dims)
}

/// Flags that place the camera.
#[derive(clap::Args, Debug, Clone)]
pub struct CameraArgs {
    /// Eye position x,y,z (world units); default: framing the whole volume.
    #[arg(long, allow_hyphen_values = true)]
    pub eye: Option<Triple>,
    /// Point looked at x,y,z; default: the volume's center.
    #[arg(long = "look-at", allow_hyphen_values = true)]
    pub look_at: Option<Triple>,
    /// Up vector x,y,z.
    #[arg(long, allow_hyphen_values = true, default_value_t = Triple(Camera::framing([1.0; 3]).up.to_array()))]
    pub up: Triple,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = Camera::framing([1.0; 3]).fov_y_deg)]
    pub fov: f32,
}

impl CameraArgs {
    /// The camera; `--eye` and `--look-at` default to the view `Camera::framing_fov` gives
    /// a volume of `extent` (world units) at this field of view.
    pub fn camera(&self, extent: [f32; 3]) -> Camera {
        let framing = Camera::framing_fov(extent, self.fov);
        Camera {
            eye: self.eye.map_or(framing.eye, |t| t.0.into()),
            look_at: self.look_at.map_or(framing.look_at, |t| t.0.into()),
            up: self.up.0.into(),
            fov_y_deg: self.fov,
        }
    }
}

impl CameraArgs {
    /// The camera for `volume` in its world; `--eye` and `--look-at` default to
    /// `Camera::framing_volume` at this field of view.
    pub fn camera_for(&self, volume: &Volume) -> Camera {
        let framing = Camera::framing_volume(volume, self.fov);
        Camera {
            eye: self.eye.map_or(framing.eye, |t| t.0.into()),
            look_at: self.look_at.map_or(framing.look_at, |t| t.0.into()),
            up: self.up.0.into(),
            fov_y_deg: self.fov,
        }
    }
}

/// Which space a volume is rendered in.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WorldArg {
    /// The file's world (patient) coordinates: its origin, spacing and orientation.
    #[default]
    Patient,
    /// Index space scaled by the spacing, origin at 0 (the orientation ignored).
    Index,
}

/// Flags for the render settings: iso, method, normals, shading and image size.
#[derive(clap::Args, Debug, Clone)]
pub struct ShadingArgs {
    /// Iso value in data units (0-255 for 8-bit data); default: the volume's suggestion.
    #[arg(long, allow_negative_numbers = true)]
    pub iso: Option<f32>,
    /// A surface: iso value, colour r,g,b in 0..=1 (default --diffuse) and opacity in
    /// (0, 1] (default 1, opaque). Repeat for several surfaces (at most 8), composited in
    /// ray order; with --iso too, that iso value is one more opaque surface, listed first.
    /// Example: --surface 40:0.9,0.8,0.7:0.3 --surface 100.
    #[arg(
        long = "surface",
        value_name = "ISO[:R,G,B[:OPACITY]]",
        allow_hyphen_values = true
    )]
    pub surfaces: Vec<SurfaceArg>,
    /// Intersection method.
    #[arg(long, value_enum, default_value_t = RenderSettings::default().method)]
    pub method: Method,
    /// Refinement steps of Neubauer's and Parker's methods.
    #[arg(long, default_value_t = RenderSettings::default().bisections)]
    pub bisections: u32,
    /// Normals.
    #[arg(long, value_enum, default_value_t = RenderSettings::default().normals)]
    pub normals: Normals,
    /// Per-cell range test (entry-exit is the paper's).
    #[arg(long = "range-test", value_enum, default_value_t = RenderSettings::default().range_test)]
    pub range_test: RangeTest,
    /// Empty-space skipping.
    #[arg(long, value_enum, default_value_t = Switch::from(RenderSettings::default().skipping))]
    pub skipping: Switch,
    /// Stop refining once |f - iso| is at most this (data units).
    #[arg(long, default_value_t = RenderSettings::default().tolerance)]
    pub tolerance: f32,
    /// Light direction x,y,z (towards the light), or "headlight".
    #[arg(long, allow_hyphen_values = true, default_value_t = LightArg(RenderSettings::default().light))]
    pub light: LightArg,
    /// Workgroup shape WxH of the ray-cast kernel.
    #[arg(long, default_value_t = Pair(RenderSettings::default().workgroup))]
    pub workgroup: Pair,
    /// Diffuse colour r,g,b in 0..=1.
    #[arg(long, value_parser = parse_unit_colour,
          default_value_t = Triple(RenderSettings::default().diffuse))]
    pub diffuse: Triple,
    /// Specular colour r,g,b in 0..=1.
    #[arg(long, value_parser = parse_unit_colour,
          default_value_t = Triple(RenderSettings::default().specular))]
    pub specular: Triple,
    /// Ambient fraction of the diffuse colour, in 0..=1.
    #[arg(long, default_value_t = RenderSettings::default().ambient)]
    pub ambient: f32,
    /// Phong shininess exponent.
    #[arg(long, default_value_t = RenderSettings::default().shininess)]
    pub shininess: f32,
    /// Background r,g,b,a in 0..=1.
    #[arg(long, default_value_t = Rgba(RenderSettings::default().background))]
    pub background: Rgba,
    /// Finish Parker's bisection with a secant step.
    #[arg(long = "secant-finish")]
    pub secant_finish: bool,
    /// Step of the central-difference normals, in voxels.
    #[arg(long = "normal-step", default_value_t = RenderSettings::default().normal_step)]
    pub normal_step: f32,
    /// How samples between texels are filtered: the sampler's hardware trilinear, or the
    /// software interpolant of the cell's corners (what bricked volumes always use).
    #[arg(long, value_enum, default_value = "hardware")]
    pub filter: Filter,
    /// Clip planes, crop box and caps.
    #[command(flatten)]
    pub clip: ClipArgs,
    /// Image width in pixels.
    #[arg(long, default_value_t = RenderSettings::default().width)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = RenderSettings::default().height)]
    pub height: u32,
}

impl ShadingArgs {
    /// The validated render settings; `default_iso` is called when `--iso` is not given.
    pub fn settings(&self, default_iso: impl FnOnce() -> f32) -> Result<RenderSettings> {
        let settings = RenderSettings {
            width: self.width,
            height: self.height,
            iso: self.iso.unwrap_or_else(default_iso),
            method: self.method,
            bisections: self.bisections,
            normals: self.normals,
            range_test: self.range_test,
            skipping: self.skipping.into(),
            tolerance: self.tolerance,
            light: self.light.0,
            workgroup: self.workgroup.0,
            diffuse: self.diffuse.0,
            specular: self.specular.0,
            ambient: self.ambient,
            shininess: self.shininess,
            background: self.background.0,
            secant_finish: self.secant_finish,
            normal_step: self.normal_step,
            filter: self.filter,
            surfaces: self.surface_list()?,
            clip: self.clip.clip()?,
            ..RenderSettings::default()
        };
        settings.validate()?;
        Ok(settings)
    }
}

impl ShadingArgs {
    /// The `--surface` list (with `--iso` first when both are given); empty without
    /// `--surface`: the one surface of `--iso`.
    fn surface_list(&self) -> Result<Surfaces> {
        if self.surfaces.is_empty() {
            return Ok(Surfaces::default());
        }
        let colour = |c: Option<[f32; 3]>| c.unwrap_or(self.diffuse.0);
        let list: Vec<Surface> = self
            .iso
            .map(|iso| Surface::opaque(iso, self.diffuse.0))
            .into_iter()
            .chain(self.surfaces.iter().map(|s| Surface {
                iso: s.iso,
                color: colour(s.color),
                opacity: s.opacity,
            }))
            .collect();
        Ok(Surfaces::new(&list)?)
    }
}

/// Flags for clipping: planes, crop box and caps (world coordinates).
#[derive(clap::Args, Debug, Clone)]
pub struct ClipArgs {
    /// A clip plane NX,NY,NZ,D in world coordinates: keeps the side where n·x <= d (cuts
    /// away the side the normal points to). Repeat for up to 6 planes.
    /// Example: --clip 0,0,1,60 keeps z <= 60.
    #[arg(long = "clip", value_name = "NX,NY,NZ,D", allow_hyphen_values = true)]
    pub clip: Vec<PlaneArg>,
    /// A crop box X0,Y0,Z0,X1,Y1,Z1 in world coordinates: what lies outside it is cut away.
    #[arg(long, value_name = "X0,Y0,Z0,X1,Y1,Z1", allow_hyphen_values = true)]
    pub crop: Option<CropArg>,
    /// Caps: draw the clip planes and crop box faces where they cut through an object
    /// (off: the surface is seen from inside there). The volume's own faces are always
    /// capped.
    #[arg(long, value_enum, default_value_t = Switch::from(Clip::default().caps))]
    pub caps: Switch,
}

impl ClipArgs {
    /// The validated clip.
    pub fn clip(&self) -> Result<Clip> {
        let planes: Vec<ClipPlane> = self.clip.iter().map(|p| p.0).collect();
        Ok(Clip::new(
            &planes,
            self.crop.map(|c| c.0),
            self.caps.into(),
        )?)
    }
}

/// Warns when no cell of a volume whose samples span `[lo, hi]` contains the iso value.
pub fn warn_if_iso_outside([lo, hi]: [f64; 2], iso: f32) {
    if f64::from(iso) < lo || f64::from(iso) > hi {
        eprintln!(
            "warning: iso {iso} is outside the volume's range [{lo}, {hi}]: no surface can be hit"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Light;

    #[test]
    fn defaults_print_in_the_form_they_parse() {
        let d = RenderSettings::default();
        for t in [
            Triple(d.diffuse),
            Triple(d.specular),
            Triple([0.0, -1.5, 1e-3]),
        ] {
            assert_eq!(t.to_string().parse::<Triple>(), Ok(t));
        }
        let bg = Rgba(d.background);
        assert_eq!(bg.to_string().parse::<Rgba>(), Ok(bg));
        assert_eq!(Pair(d.workgroup).to_string(), "8x8");
        assert_eq!("16 x 4".parse::<Pair>(), Ok(Pair([16, 4])));
        for l in [Light::Headlight, Light::Direction([1.0, 0.5, -2.0])] {
            assert_eq!(LightArg(l).to_string().parse::<LightArg>(), Ok(LightArg(l)));
        }
        assert!("1,2".parse::<Triple>().is_err());
        assert!("1,nan,2".parse::<Triple>().is_err());
        assert!(parse_unit_colour("1.5,0,0").is_err());
        assert_eq!(parse_dims("2x3,4"), Ok([2, 3, 4]));
        assert!(parse_dims("0,2,2").unwrap_err().contains("zero"));
    }
}
