//! The plain C structs of the API, each with a `struct_size` where a caller fills it in
//! (versioned: a later isocast that adds fields tells old callers apart by it), the
//! constants their `uint32_t` selectors take, and their conversions to the Rust types,
//! checked (a C enum value out of range is an error, not undefined behaviour).

use std::ffi::c_void;

use glam::{DMat3, DVec3, Mat4, Vec3};

use super::status::{check_size, Failure};
use crate::render::{
    Camera, Clip, ClipPlane, CropBox, HostProjection, Light, Method, Normals, Pick, PickHit,
    RenderSettings, Surface, Surfaces,
};
use crate::volume::VoxelType;

/// `VkInstance` (the header takes the type from `vulkan/vulkan.h`).
pub type VkInstance = *mut c_void;
/// `VkPhysicalDevice`.
pub type VkPhysicalDevice = *mut c_void;
/// `VkDevice`.
pub type VkDevice = *mut c_void;
/// `VkCommandBuffer`.
pub type VkCommandBuffer = *mut c_void;
/// `VkImageView` (a 64-bit non-dispatchable handle).
pub type VkImageView = u64;
/// `VkSemaphore` (a 64-bit non-dispatchable handle).
pub type VkSemaphore = u64;

/// Intersection method: fixed steps with a midpoint.
pub const ISOCAST_METHOD_MIDPOINT: u32 = 0;
/// Intersection method: Neubauer's linear interpolation then bisection.
pub const ISOCAST_METHOD_NEUBAUER: u32 = 1;
/// Intersection method: Parker (Marmitt) cubic isolation then bisection.
pub const ISOCAST_METHOD_PARKER: u32 = 2;
/// Intersection method: Neubauer on software trilinear samples.
pub const ISOCAST_METHOD_NEUBAUER_SOFT: u32 = 3;

/// Normals: central differences of the samples.
pub const ISOCAST_NORMALS_CENTRAL2: u32 = 0;
/// Normals: fourth-order central differences.
pub const ISOCAST_NORMALS_CENTRAL4: u32 = 1;
/// Normals: the analytic gradient of the trilinear interpolant.
pub const ISOCAST_NORMALS_GRADIENT: u32 = 2;

/// Sample type: unsigned 8-bit.
pub const ISOCAST_VOXEL_U8: u32 = 0;
/// Sample type: unsigned 16-bit.
pub const ISOCAST_VOXEL_U16: u32 = 1;
/// Sample type: signed 16-bit.
pub const ISOCAST_VOXEL_I16: u32 = 2;
/// Sample type: 32-bit float.
pub const ISOCAST_VOXEL_F32: u32 = 3;

/// Surfaces one frame may show.
pub const ISOCAST_MAX_SURFACES: usize = 8;
/// Clip planes one frame may cut with.
pub const ISOCAST_MAX_CLIP_PLANES: usize = 6;
const _: () = assert!(ISOCAST_MAX_SURFACES == crate::render::kernels::ids::MAX_SURFACES);
const _: () = assert!(ISOCAST_MAX_CLIP_PLANES == crate::render::clip::MAX_CLIP_PLANES);

/// One isosurface: its iso value (data units), colour (linear 0..1) and opacity (1: opaque).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct IsocastSurface {
    /// Iso value in data units.
    pub iso: f32,
    /// Colour r, g, b in 0..1.
    pub color: [f32; 3],
    /// Opacity in (0, 1].
    pub opacity: f32,
}

/// A clip plane: points with `dot(normal, p) > offset` (world units) are cut away.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct IsocastClipPlane {
    /// The plane's normal (world), pointing into what is cut away.
    pub normal: [f32; 3],
    /// The plane's offset along the normal.
    pub offset: f32,
}

/// What to render. Fill with `isocast_settings_init` (defaults, `struct_size`), then change
/// fields.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct IsocastSettings {
    /// `sizeof(IsocastSettings)`.
    pub struct_size: u32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Iso value (data units) of the one opaque surface when `surface_count` is 0.
    pub iso: f32,
    /// `ISOCAST_METHOD_*`.
    pub method: u32,
    /// Bisection steps after a bracket is found.
    pub bisections: u32,
    /// `ISOCAST_NORMALS_*`.
    pub normals: u32,
    /// Empty-space skipping (1) or none (0); images are the same either way.
    pub skipping: u32,
    /// 1: the light sits at the eye; 0: it comes from `light_direction` (world).
    pub headlight: u32,
    /// Direction towards the light (world) when `headlight` is 0.
    pub light_direction: [f32; 3],
    /// Diffuse colour of the one surface when `surface_count` is 0.
    pub diffuse: [f32; 3],
    /// Ambient term.
    pub ambient: f32,
    /// Specular colour.
    pub specular: [f32; 3],
    /// Phong exponent.
    pub shininess: f32,
    /// Colour r, g, b, a where rays miss.
    pub background: [f32; 4],
    /// How many of `surfaces` are used (0: the one opaque surface of `iso`, `diffuse`).
    pub surface_count: u32,
    /// Surfaces composited in ray order.
    pub surfaces: [IsocastSurface; ISOCAST_MAX_SURFACES],
    /// How many of `clip_planes` cut.
    pub clip_plane_count: u32,
    /// Clip planes (world).
    pub clip_planes: [IsocastClipPlane; ISOCAST_MAX_CLIP_PLANES],
    /// 1: also crop to the box `crop_lo`..`crop_hi` (world).
    pub has_crop: u32,
    /// The crop box's low corner.
    pub crop_lo: [f32; 3],
    /// The crop box's high corner.
    pub crop_hi: [f32; 3],
    /// 1: close the cut objects with caps on the cut faces.
    pub caps: u32,
    /// 1: `record` also writes the premultiplied colour (`IsocastHostTarget.premultiplied`).
    pub output_premultiplied: u32,
}

/// A pinhole camera in the volume's world: eye, look-at point, up, vertical field of view.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct IsocastCamera {
    /// `sizeof(IsocastCamera)`.
    pub struct_size: u32,
    /// The eye (world).
    pub eye: [f32; 3],
    /// The point looked at (world).
    pub look_at: [f32; 3],
    /// Up (world).
    pub up: [f32; 3],
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
}

/// A volume in the caller's memory (copied by `isocast_volume_from_memory`).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct IsocastVolumeDesc {
    /// `sizeof(IsocastVolumeDesc)`.
    pub struct_size: u32,
    /// `ISOCAST_VOXEL_*`.
    pub voxel_type: u32,
    /// Samples along x, y, z.
    pub dims: [u32; 3],
    /// Sample spacing (world units) when `has_index_to_world` is 0.
    pub spacing: [f32; 3],
    /// The samples, x fastest, native byte order.
    pub data: *const c_void,
    /// Bytes at `data`: the product of `dims` times the bytes per sample.
    pub data_bytes: u64,
    /// 1: `index_to_world` places the samples (oblique or sheared grids included).
    pub has_index_to_world: u32,
    /// Rows of the 3×4 index→world affine, row-major: `[direction·spacing | origin]`.
    pub index_to_world: [f64; 12],
}

/// How to read a headerless raw file (`isocast_volume_from_file_with`; formats with a
/// header ignore it), as the CLI's `--dims --type --endian --spacing` say it. Zeroed
/// fields take the file name's (`name_256x256x128_uint8.raw`) or the defaults.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct IsocastRawOptions {
    /// `sizeof(IsocastRawOptions)`.
    pub struct_size: u32,
    /// Samples along x, y, z; all 0: from the file name.
    pub dims: [u32; 3],
    /// 1: `voxel_type` holds the sample type; 0: from the file name, else u8.
    pub has_voxel_type: u32,
    /// `ISOCAST_VOXEL_*` when `has_voxel_type` is 1.
    pub voxel_type: u32,
    /// 1: multi-byte samples are big-endian; 0: little-endian.
    pub big_endian: u32,
    /// Spacing (world units); all 0: the file's, or 1.
    pub spacing: [f32; 3],
}

impl IsocastRawOptions {
    pub(crate) fn to_rust(self) -> Result<crate::volume::RawOptions, Failure> {
        check_size(
            "IsocastRawOptions",
            self.struct_size,
            std::mem::size_of::<Self>(),
        )?;
        let dims = match self.dims {
            [0, 0, 0] => None,
            d if d.contains(&0) => {
                return Err(Failure::invalid(format!(
                    "dims {d:?}: all zero (from the name) or all positive"
                )))
            }
            d => Some(d),
        };
        let voxel_type = flag(self.has_voxel_type, "has_voxel_type")?
            .then(|| voxel_type(self.voxel_type))
            .transpose()?;
        let endian = if flag(self.big_endian, "big_endian")? {
            crate::volume::raw::Endian::Big
        } else {
            crate::volume::raw::Endian::Little
        };
        let spacing = (self.spacing != [0.0; 3]).then_some(self.spacing);
        Ok(crate::volume::RawOptions {
            dims,
            voxel_type,
            endian,
            spacing,
            stream: false,
        })
    }
}

/// What a volume is (`isocast_volume_info`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct IsocastVolumeInfo {
    /// `sizeof(IsocastVolumeInfo)`.
    pub struct_size: u32,
    /// Samples along x, y, z.
    pub dims: [u32; 3],
    /// `ISOCAST_VOXEL_*`.
    pub voxel_type: u32,
    /// Spacing (world units).
    pub spacing: [f32; 3],
    /// Smallest and largest sample value.
    pub min: f64,
    /// Largest sample value.
    pub max: f64,
    /// Rows of the index→world affine, `[direction·spacing | origin]`.
    pub index_to_world: [f64; 12],
}

/// Where `isocast_render` writes its frame: buffers the caller owns.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct IsocastImage {
    /// `sizeof(IsocastImage)`.
    pub struct_size: u32,
    /// RGBA8 pixels, row 0 at the top: at least width·height·4 bytes.
    pub rgba: *mut u8,
    /// Bytes at `rgba`.
    pub rgba_bytes: u64,
    /// Per-pixel world distance to the hit (`INFINITY` for a miss), or NULL.
    pub depth: *mut f32,
    /// Floats at `depth`.
    pub depth_count: u64,
    /// Set by the call: the dispatch's GPU time in ms, or -1 without timestamps.
    pub gpu_ms: f64,
}

/// What a pixel's ray hits first (`isocast_pick`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct IsocastPick {
    /// `sizeof(IsocastPick)`.
    pub struct_size: u32,
    /// 1 if the ray hit something; the fields below are set only then.
    pub hit: u32,
    /// World position of the hit.
    pub position: [f64; 3],
    /// World distance along the pixel's unit ray.
    pub depth: f32,
    /// The interpolated value there (data units).
    pub value: f64,
    /// Unit outward normal (world).
    pub normal: [f32; 3],
    /// Index of the surface hit (in the settings' list, or 0 for the one surface).
    pub surface: u32,
    /// 1 when the hit is a cap on a cut face.
    pub on_cap: u32,
}

/// The host's storage images `isocast_record` writes (all `GENERAL` layout when the
/// commands run; see the Rust `HostTarget`).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct IsocastHostTarget {
    /// `sizeof(IsocastHostTarget)`.
    pub struct_size: u32,
    /// An `R8G8B8A8_UNORM` storage image view: the colour.
    pub color: VkImageView,
    /// An `R32_SFLOAT` storage image view: world distance to the hit, +inf for a miss.
    pub depth: VkImageView,
    /// An `R32G32B32A32_SFLOAT` view for `output_premultiplied`, else 0 (VK_NULL_HANDLE).
    pub premultiplied: VkImageView,
    /// Width of the images.
    pub width: u32,
    /// Height of the images.
    pub height: u32,
}

/// The host's projection for depth compositing (see the Rust `HostProjection`).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct IsocastHostProjection {
    /// `sizeof(IsocastHostProjection)`.
    pub struct_size: u32,
    /// Clip-from-world (projection · view), column-major as GLSL and glm store it, Vulkan
    /// clip space (NDC y down).
    pub clip_from_world: [f32; 16],
    /// The depth the host clears to (1 for LESS, 0 for reversed Z).
    pub cleared_depth: f32,
    /// Width of the images the passes cover.
    pub width: u32,
    /// Height of the images the passes cover.
    pub height: u32,
}

/// A host's own Vulkan objects, for `isocast_context_from_raw`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct IsocastHostHandles {
    /// `sizeof(IsocastHostHandles)`.
    pub struct_size: u32,
    /// The host's instance (Vulkan 1.2 or later).
    pub instance: VkInstance,
    /// The physical device `device` was made on.
    pub physical_device: VkPhysicalDevice,
    /// The host's device, with `timelineSemaphore` enabled.
    pub device: VkDevice,
    /// The queue family isocast records and submits for (with compute).
    pub queue_family: u32,
    /// The queue in that family isocast submits its own work to.
    pub queue_index: u32,
    /// 1 if the host enabled `bufferDeviceAddress` (bricked volumes need it).
    pub buffer_device_address: u32,
}

fn flag(value: u32, what: &str) -> Result<bool, Failure> {
    match value {
        0 => Ok(false),
        1 => Ok(true),
        v => Err(Failure::invalid(format!("{what} is {v}, must be 0 or 1"))),
    }
}

pub(crate) fn voxel_type(value: u32) -> Result<VoxelType, Failure> {
    Ok(match value {
        ISOCAST_VOXEL_U8 => VoxelType::U8,
        ISOCAST_VOXEL_U16 => VoxelType::U16,
        ISOCAST_VOXEL_I16 => VoxelType::I16,
        ISOCAST_VOXEL_F32 => VoxelType::F32,
        v => {
            return Err(Failure::invalid(format!(
                "voxel_type {v} is not an ISOCAST_VOXEL_* value"
            )))
        }
    })
}

pub(crate) fn voxel_type_code(t: VoxelType) -> u32 {
    match t {
        VoxelType::U8 => ISOCAST_VOXEL_U8,
        VoxelType::U16 => ISOCAST_VOXEL_U16,
        VoxelType::I16 => ISOCAST_VOXEL_I16,
        VoxelType::F32 => ISOCAST_VOXEL_F32,
    }
}

/// The index→world affine from its three rows `[axes | origin]`.
pub(crate) fn affine(rows: &[f64; 12]) -> (DVec3, DMat3) {
    let r = |i: usize| {
        [
            rows[4 * i],
            rows[4 * i + 1],
            rows[4 * i + 2],
            rows[4 * i + 3],
        ]
    };
    let (a, b, c) = (r(0), r(1), r(2));
    let column = |j: usize| DVec3::new(a[j], b[j], c[j]);
    (
        DVec3::new(a[3], b[3], c[3]),
        DMat3::from_cols(column(0), column(1), column(2)),
    )
}

impl IsocastSettings {
    /// isocast's defaults (`RenderSettings::default()`), with `struct_size` set.
    pub fn defaults() -> Self {
        let d = RenderSettings::default();
        Self {
            struct_size: std::mem::size_of::<Self>() as u32,
            width: d.width,
            height: d.height,
            iso: d.iso,
            method: match d.method {
                Method::Midpoint => ISOCAST_METHOD_MIDPOINT,
                Method::Neubauer => ISOCAST_METHOD_NEUBAUER,
                Method::Parker => ISOCAST_METHOD_PARKER,
                Method::NeubauerSoft => ISOCAST_METHOD_NEUBAUER_SOFT,
            },
            bisections: d.bisections,
            normals: match d.normals {
                Normals::Central2 => ISOCAST_NORMALS_CENTRAL2,
                Normals::Central4 => ISOCAST_NORMALS_CENTRAL4,
                Normals::Gradient => ISOCAST_NORMALS_GRADIENT,
            },
            skipping: u32::from(d.skipping),
            headlight: u32::from(matches!(d.light, Light::Headlight)),
            light_direction: match d.light {
                Light::Direction(v) => v,
                Light::Headlight => [0.0, 0.0, 1.0],
            },
            diffuse: d.diffuse,
            ambient: d.ambient,
            specular: d.specular,
            shininess: d.shininess,
            background: d.background,
            surface_count: 0,
            surfaces: [IsocastSurface::default(); ISOCAST_MAX_SURFACES],
            clip_plane_count: 0,
            clip_planes: [IsocastClipPlane::default(); ISOCAST_MAX_CLIP_PLANES],
            has_crop: 0,
            crop_lo: [0.0; 3],
            crop_hi: [0.0; 3],
            caps: 0,
            output_premultiplied: u32::from(d.output_premultiplied),
        }
    }

    /// The Rust settings, every field checked.
    pub(crate) fn to_rust(self) -> Result<RenderSettings, Failure> {
        check_size(
            "IsocastSettings",
            self.struct_size,
            std::mem::size_of::<Self>(),
        )?;
        let method = match self.method {
            ISOCAST_METHOD_MIDPOINT => Method::Midpoint,
            ISOCAST_METHOD_NEUBAUER => Method::Neubauer,
            ISOCAST_METHOD_PARKER => Method::Parker,
            ISOCAST_METHOD_NEUBAUER_SOFT => Method::NeubauerSoft,
            v => {
                return Err(Failure::invalid(format!(
                    "method {v} is not an ISOCAST_METHOD_* value"
                )))
            }
        };
        let normals = match self.normals {
            ISOCAST_NORMALS_CENTRAL2 => Normals::Central2,
            ISOCAST_NORMALS_CENTRAL4 => Normals::Central4,
            ISOCAST_NORMALS_GRADIENT => Normals::Gradient,
            v => {
                return Err(Failure::invalid(format!(
                    "normals {v} is not an ISOCAST_NORMALS_* value"
                )))
            }
        };
        let surface_count = self.surface_count as usize;
        if surface_count > ISOCAST_MAX_SURFACES {
            return Err(Failure::invalid(format!(
                "surface_count {surface_count} is over ISOCAST_MAX_SURFACES ({ISOCAST_MAX_SURFACES})"
            )));
        }
        let surfaces: Vec<Surface> = self.surfaces[..surface_count]
            .iter()
            .map(|s| Surface {
                iso: s.iso,
                color: s.color,
                opacity: s.opacity,
            })
            .collect();
        let plane_count = self.clip_plane_count as usize;
        if plane_count > ISOCAST_MAX_CLIP_PLANES {
            return Err(Failure::invalid(format!(
                "clip_plane_count {plane_count} is over ISOCAST_MAX_CLIP_PLANES ({ISOCAST_MAX_CLIP_PLANES})"
            )));
        }
        let planes: Vec<ClipPlane> = self.clip_planes[..plane_count]
            .iter()
            .map(|p| ClipPlane::new(p.normal, p.offset))
            .collect();
        let crop = flag(self.has_crop, "has_crop")?.then_some(CropBox {
            lo: self.crop_lo,
            hi: self.crop_hi,
        });
        let settings = RenderSettings {
            width: self.width,
            height: self.height,
            iso: self.iso,
            method,
            bisections: self.bisections,
            normals,
            skipping: flag(self.skipping, "skipping")?,
            light: if flag(self.headlight, "headlight")? {
                Light::Headlight
            } else {
                Light::Direction(self.light_direction)
            },
            diffuse: self.diffuse,
            ambient: self.ambient,
            specular: self.specular,
            shininess: self.shininess,
            background: self.background,
            surfaces: Surfaces::new(&surfaces)?,
            clip: Clip::new(&planes, crop, flag(self.caps, "caps")?)?,
            output_premultiplied: flag(self.output_premultiplied, "output_premultiplied")?,
            ..RenderSettings::default()
        };
        settings.validate()?;
        Ok(settings)
    }
}

impl IsocastCamera {
    pub(crate) fn from_rust(camera: &Camera) -> Self {
        Self {
            struct_size: std::mem::size_of::<Self>() as u32,
            eye: camera.eye.to_array(),
            look_at: camera.look_at.to_array(),
            up: camera.up.to_array(),
            fov_y_deg: camera.fov_y_deg,
        }
    }

    pub(crate) fn to_rust(self) -> Result<Camera, Failure> {
        check_size(
            "IsocastCamera",
            self.struct_size,
            std::mem::size_of::<Self>(),
        )?;
        Ok(Camera {
            eye: Vec3::from_array(self.eye),
            look_at: Vec3::from_array(self.look_at),
            up: Vec3::from_array(self.up),
            fov_y_deg: self.fov_y_deg,
        })
    }
}

impl IsocastPick {
    pub(crate) fn set(&mut self, pick: Option<Pick>) {
        *self = Self {
            struct_size: self.struct_size,
            ..Self::default()
        };
        if let Some(p) = pick {
            self.hit = 1;
            self.position = p.position;
            self.depth = p.depth;
            self.value = p.value;
            self.normal = p.normal;
            let (surface, on_cap) = match p.hit {
                PickHit::Surface { surface } => (surface, 0),
                PickHit::Cap { surface, .. } => (surface, 1),
            };
            self.surface = surface as u32;
            self.on_cap = on_cap;
        }
    }
}

impl IsocastHostProjection {
    pub(crate) fn to_rust(self) -> Result<HostProjection, Failure> {
        check_size(
            "IsocastHostProjection",
            self.struct_size,
            std::mem::size_of::<Self>(),
        )?;
        Ok(HostProjection {
            clip_from_world: Mat4::from_cols_array(&self.clip_from_world),
            cleared_depth: self.cleared_depth,
        })
    }
}
