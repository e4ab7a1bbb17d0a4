//! The float64 CPU reference ray caster: for every pixel, the first hit on the surface as
//! the README's conventions define it ({f ≥ iso}, caps where a ray enters the volume
//! inside the object), and the interpolant's exact gradient there.
//!
//! It shares nothing with the GPU path but the `Volume` and the `Camera` value: rays come
//! from the written conventions (`rays`), the walk merges plane crossings instead of
//! stepping cells (`trace`), each piece's cubic is multiplied out from the corner weights
//! (`field`) and its roots come in closed form, polished by Newton (`cubic`), where the
//! kernel splits at extrema and bisects. It deliberately has no speed-ups (no skipping):
//! it is a truth to compare against.

pub mod accuracy;
pub mod composite;
pub mod cubic;
pub mod field;
pub mod rays;
pub mod trace;
mod walk;

use glam::DVec3;

use crate::error::Result;
use crate::render::{Camera, Clip, RenderSettings};
use crate::volume::Volume;

pub use composite::{CompositePixel, Crossing};
pub use field::Trilinear;
pub use rays::{CameraRays, IndexRays};
pub use trace::{trace, trace_cut, Cuts, HitKind, RayHit};

/// Exact hits for one image.
#[derive(Clone, Debug)]
pub struct ReferenceFrame {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Distance from the eye (world units); `+inf` for a miss.
    pub depth: Vec<f64>,
    /// Gradient direction of the normal at the hit, world units (zero for a miss): the
    /// interpolant's gradient on the surface, the face's inward normal on a cap.
    pub gradient: Vec<DVec3>,
    /// The unit ray direction of each pixel (world).
    pub direction: Vec<DVec3>,
    /// What each pixel's ray hit.
    pub kind: Vec<HitKind>,
}

impl ReferenceFrame {
    /// The number of pixels whose ray hit the surface.
    pub fn hit_count(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }

    /// The number of pixels whose hit is of `kind`.
    pub fn count(&self, kind: HitKind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }
}

/// One pixel's ray direction and hit.
type Pixel = (DVec3, Option<RayHit>);

/// `pixel(x, y)` for every pixel, row-major, rows spread over the machine's threads (one
/// row at a time: their cost varies a lot across the image).
fn per_pixel<T: Send>(width: u32, height: u32, pixel: impl Fn(u32, u32) -> T + Sync) -> Vec<T> {
    let next_row = std::sync::atomic::AtomicU32::new(0);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut rows: Vec<(u32, Vec<T>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let y = next_row.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        if y >= height {
                            return done;
                        }
                        done.push((y, (0..width).map(|x| pixel(x, y)).collect()));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().expect("a reference worker panicked"))
            .collect()
    });
    rows.sort_by_key(|(y, _)| *y);
    rows.into_iter().flat_map(|(_, row)| row).collect()
}

/// Renders the exact first hits for `width`×`height` pixels.
pub fn render(
    volume: &Volume,
    camera: &Camera,
    width: u32,
    height: u32,
    iso: f64,
) -> Result<ReferenceFrame> {
    render_clipped(volume, camera, width, height, iso, &Clip::none())
}

/// Renders the exact first hits within what `clip` keeps (world coordinates).
pub fn render_clipped(
    volume: &Volume,
    camera: &Camera,
    width: u32,
    height: u32,
    iso: f64,
    clip: &Clip,
) -> Result<ReferenceFrame> {
    clip.validate()?;
    let rays = CameraRays::new(camera, width, height)?;
    let field = Trilinear::new(volume);
    // Traced in index space (unit spacing) through the volume's whole affine.
    let index = IndexRays::new(&volume.world);
    let cuts = index.cuts(clip);
    let pixels = per_pixel(width, height, |x, y| -> Pixel {
        let dir = rays.direction(x, y);
        let (eye, index_dir) = index.ray(rays.eye, dir);
        let hit = trace_cut(&field, DVec3::ONE, eye, index_dir, iso, &cuts).map(|mut h| {
            // The view-direction fallback of a flat hit is the world ray's own.
            h.gradient = if h.kind == HitKind::Flat && h.gradient == index_dir {
                dir
            } else {
                index.gradient_to_world(h.gradient)
            };
            h
        });
        (dir, hit)
    });
    let n = width as usize * height as usize;
    let mut frame = ReferenceFrame {
        width,
        height,
        depth: Vec::with_capacity(n),
        gradient: Vec::with_capacity(n),
        direction: Vec::with_capacity(n),
        kind: Vec::with_capacity(n),
    };
    for (dir, hit) in pixels {
        frame.direction.push(dir);
        match hit {
            Some(h) => {
                frame.depth.push(h.t);
                frame.gradient.push(h.gradient);
                frame.kind.push(h.kind);
            }
            None => {
                frame.depth.push(f64::INFINITY);
                frame.gradient.push(DVec3::ZERO);
                frame.kind.push(HitKind::Miss);
            }
        }
    }
    Ok(frame)
}

/// The exact composite of the settings' surfaces (`RenderSettings::surface_list`) for
/// every pixel of `settings.width`×`settings.height`, shaded as the kernel shades with
/// the interpolant's exact gradient (compare with GPU frames rendered with
/// `Normals::Gradient`).
pub fn render_composite(
    volume: &Volume,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<Vec<CompositePixel>> {
    settings.validate()?;
    let rays = CameraRays::new(camera, settings.width, settings.height)?;
    let field = Trilinear::new(volume);
    // Traced in index space (unit spacing) through the volume's whole affine, as `render`.
    let index = IndexRays::new(&volume.world);
    let surfaces = settings.surface_list();
    let cuts = index.cuts(&settings.clip);
    Ok(per_pixel(settings.width, settings.height, |x, y| {
        let dir = rays.direction(x, y);
        let (eye, index_dir) = index.ray(rays.eye, dir);
        let mut all = composite::crossings(&field, DVec3::ONE, eye, index_dir, &surfaces, &cuts);
        for c in &mut all {
            // A cap seen from an eye inside the box faces along the world ray.
            c.gradient = if c.gradient == index_dir {
                dir
            } else {
                index.gradient_to_world(c.gradient)
            };
        }
        composite::composite(settings, &surfaces, dir, all)
    }))
}
