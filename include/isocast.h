/* isocast's C API, generated from src/capi/ by cbindgen (build.rs): do not edit.
 * Status codes, last error, handles and threads: see src/capi/mod.rs and the README. */

#ifndef ISOCAST_H
#define ISOCAST_H

#include <stdint.h>
#include <vulkan/vulkan.h>

/**
 * Frames with recorded commands that may be pending at once without waiting.
 */
#define ISOCAST_RECORD_SLOTS 3

/**
 * Success.
 */
#define ISOCAST_OK 0

/**
 * A required pointer was NULL.
 */
#define ISOCAST_ERROR_NULL_POINTER 1

/**
 * A struct's `struct_size` is not one this library knows.
 */
#define ISOCAST_ERROR_STRUCT_SIZE 2

/**
 * An argument or setting is out of range or inconsistent.
 */
#define ISOCAST_ERROR_INVALID_ARGUMENT 3

/**
 * The volume (file or memory) is malformed.
 */
#define ISOCAST_ERROR_BAD_VOLUME 4

/**
 * A file could not be read.
 */
#define ISOCAST_ERROR_IO 5

/**
 * No loader, no usable device, or a device without a feature isocast needs.
 */
#define ISOCAST_ERROR_DEVICE 6

/**
 * A size over a device limit (e.g. a volume over the memory budget).
 */
#define ISOCAST_ERROR_OVER_LIMIT 7

/**
 * GPU work (or a recorded frame's signal) did not finish in time.
 */
#define ISOCAST_ERROR_TIMEOUT 8

/**
 * A Vulkan call failed.
 */
#define ISOCAST_ERROR_VULKAN 9

/**
 * GPU memory could not be allocated.
 */
#define ISOCAST_ERROR_OUT_OF_MEMORY 10

/**
 * A bug in isocast: a panic, caught at the boundary.
 */
#define ISOCAST_ERROR_PANIC 11

/**
 * Intersection method: fixed steps with a midpoint.
 */
#define ISOCAST_METHOD_MIDPOINT 0

/**
 * Intersection method: Neubauer's linear interpolation then bisection.
 */
#define ISOCAST_METHOD_NEUBAUER 1

/**
 * Intersection method: Parker (Marmitt) cubic isolation then bisection.
 */
#define ISOCAST_METHOD_PARKER 2

/**
 * Intersection method: Neubauer on software trilinear samples.
 */
#define ISOCAST_METHOD_NEUBAUER_SOFT 3

/**
 * Normals: central differences of the samples.
 */
#define ISOCAST_NORMALS_CENTRAL2 0

/**
 * Normals: fourth-order central differences.
 */
#define ISOCAST_NORMALS_CENTRAL4 1

/**
 * Normals: the analytic gradient of the trilinear interpolant.
 */
#define ISOCAST_NORMALS_GRADIENT 2

/**
 * Sample type: unsigned 8-bit.
 */
#define ISOCAST_VOXEL_U8 0

/**
 * Sample type: unsigned 16-bit.
 */
#define ISOCAST_VOXEL_U16 1

/**
 * Sample type: signed 16-bit.
 */
#define ISOCAST_VOXEL_I16 2

/**
 * Sample type: 32-bit float.
 */
#define ISOCAST_VOXEL_F32 3

/**
 * Surfaces one frame may show.
 */
#define ISOCAST_MAX_SURFACES 8

/**
 * Clip planes one frame may cut with.
 */
#define ISOCAST_MAX_CLIP_PLANES 6

/**
 * The compositing passes, on one context; used by one thread at a time.
 */
typedef struct IsocastCompositor IsocastCompositor;

/**
 * A Vulkan context: a device and queue isocast renders on.
 */
typedef struct IsocastContext IsocastContext;

/**
 * A ray caster on one context, with the volume set last, and the ticket of the frame
 * being recorded (`isocast_begin_frame`).
 */
typedef struct IsocastRenderer IsocastRenderer;

/**
 * A volume on the host: samples, grid and placement in the world.
 */
typedef struct IsocastVolume IsocastVolume;

/**
 * A pinhole camera in the volume's world: eye, look-at point, up, vertical field of view.
 */
typedef struct IsocastCamera {
  /**
   * `sizeof(IsocastCamera)`.
   */
  uint32_t struct_size;
  /**
   * The eye (world).
   */
  float eye[3];
  /**
   * The point looked at (world).
   */
  float look_at[3];
  /**
   * Up (world).
   */
  float up[3];
  /**
   * Vertical field of view in degrees.
   */
  float fov_y_deg;
} IsocastCamera;

/**
 * The host's projection for depth compositing (see the Rust `HostProjection`).
 */
typedef struct IsocastHostProjection {
  /**
   * `sizeof(IsocastHostProjection)`.
   */
  uint32_t struct_size;
  /**
   * Clip-from-world (projection · view), column-major as GLSL and glm store it, Vulkan
   * clip space (NDC y down).
   */
  float clip_from_world[16];
  /**
   * The depth the host clears to (1 for LESS, 0 for reversed Z).
   */
  float cleared_depth;
  /**
   * Width of the images the passes cover.
   */
  uint32_t width;
  /**
   * Height of the images the passes cover.
   */
  uint32_t height;
} IsocastHostProjection;

/**
 * A host's own Vulkan objects, for `isocast_context_from_raw`.
 */
typedef struct IsocastHostHandles {
  /**
   * `sizeof(IsocastHostHandles)`.
   */
  uint32_t struct_size;
  /**
   * The host's instance (Vulkan 1.2 or later).
   */
  VkInstance instance;
  /**
   * The physical device `device` was made on.
   */
  VkPhysicalDevice physical_device;
  /**
   * The host's device, with `timelineSemaphore` enabled.
   */
  VkDevice device;
  /**
   * The queue family isocast records and submits for (with compute).
   */
  uint32_t queue_family;
  /**
   * The queue in that family isocast submits its own work to.
   */
  uint32_t queue_index;
  /**
   * 1 if the host enabled `bufferDeviceAddress` (bricked volumes need it).
   */
  uint32_t buffer_device_address;
} IsocastHostHandles;

/**
 * One isosurface: its iso value (data units), colour (linear 0..1) and opacity (1: opaque).
 */
typedef struct IsocastSurface {
  /**
   * Iso value in data units.
   */
  float iso;
  /**
   * Colour r, g, b in 0..1.
   */
  float color[3];
  /**
   * Opacity in (0, 1].
   */
  float opacity;
} IsocastSurface;

/**
 * A clip plane: points with `dot(normal, p) > offset` (world units) are cut away.
 */
typedef struct IsocastClipPlane {
  /**
   * The plane's normal (world), pointing into what is cut away.
   */
  float normal[3];
  /**
   * The plane's offset along the normal.
   */
  float offset;
} IsocastClipPlane;

/**
 * What to render. Fill with `isocast_settings_init` (defaults, `struct_size`), then change
 * fields.
 */
typedef struct IsocastSettings {
  /**
   * `sizeof(IsocastSettings)`.
   */
  uint32_t struct_size;
  /**
   * Image width in pixels.
   */
  uint32_t width;
  /**
   * Image height in pixels.
   */
  uint32_t height;
  /**
   * Iso value (data units) of the one opaque surface when `surface_count` is 0.
   */
  float iso;
  /**
   * `ISOCAST_METHOD_*`.
   */
  uint32_t method;
  /**
   * Bisection steps after a bracket is found.
   */
  uint32_t bisections;
  /**
   * `ISOCAST_NORMALS_*`.
   */
  uint32_t normals;
  /**
   * Empty-space skipping (1) or none (0); images are the same either way.
   */
  uint32_t skipping;
  /**
   * 1: the light sits at the eye; 0: it comes from `light_direction` (world).
   */
  uint32_t headlight;
  /**
   * Direction towards the light (world) when `headlight` is 0.
   */
  float light_direction[3];
  /**
   * Diffuse colour of the one surface when `surface_count` is 0.
   */
  float diffuse[3];
  /**
   * Ambient term.
   */
  float ambient;
  /**
   * Specular colour.
   */
  float specular[3];
  /**
   * Phong exponent.
   */
  float shininess;
  /**
   * Colour r, g, b, a where rays miss.
   */
  float background[4];
  /**
   * How many of `surfaces` are used (0: the one opaque surface of `iso`, `diffuse`).
   */
  uint32_t surface_count;
  /**
   * Surfaces composited in ray order.
   */
  struct IsocastSurface surfaces[ISOCAST_MAX_SURFACES];
  /**
   * How many of `clip_planes` cut.
   */
  uint32_t clip_plane_count;
  /**
   * Clip planes (world).
   */
  struct IsocastClipPlane clip_planes[ISOCAST_MAX_CLIP_PLANES];
  /**
   * 1: also crop to the box `crop_lo`..`crop_hi` (world).
   */
  uint32_t has_crop;
  /**
   * The crop box's low corner.
   */
  float crop_lo[3];
  /**
   * The crop box's high corner.
   */
  float crop_hi[3];
  /**
   * 1: close the cut objects with caps on the cut faces.
   */
  uint32_t caps;
  /**
   * 1: `record` also writes the premultiplied colour (`IsocastHostTarget.premultiplied`).
   */
  uint32_t output_premultiplied;
} IsocastSettings;

/**
 * Where `isocast_render` writes its frame: buffers the caller owns.
 */
typedef struct IsocastImage {
  /**
   * `sizeof(IsocastImage)`.
   */
  uint32_t struct_size;
  /**
   * RGBA8 pixels, row 0 at the top: at least width·height·4 bytes.
   */
  uint8_t *rgba;
  /**
   * Bytes at `rgba`.
   */
  uint64_t rgba_bytes;
  /**
   * Per-pixel world distance to the hit (`INFINITY` for a miss), or NULL.
   */
  float *depth;
  /**
   * Floats at `depth`.
   */
  uint64_t depth_count;
  /**
   * Set by the call: the dispatch's GPU time in ms, or -1 without timestamps.
   */
  double gpu_ms;
} IsocastImage;

/**
 * What a pixel's ray hits first (`isocast_pick`).
 */
typedef struct IsocastPick {
  /**
   * `sizeof(IsocastPick)`.
   */
  uint32_t struct_size;
  /**
   * 1 if the ray hit something; the fields below are set only then.
   */
  uint32_t hit;
  /**
   * World position of the hit.
   */
  double position[3];
  /**
   * World distance along the pixel's unit ray.
   */
  float depth;
  /**
   * The interpolated value there (data units).
   */
  double value;
  /**
   * Unit outward normal (world).
   */
  float normal[3];
  /**
   * Index of the surface hit (in the settings' list, or 0 for the one surface).
   */
  uint32_t surface;
  /**
   * 1 when the hit is a cap on a cut face.
   */
  uint32_t on_cap;
} IsocastPick;

/**
 * The host's storage images `isocast_record` writes (all `GENERAL` layout when the
 * commands run; see the Rust `HostTarget`).
 */
typedef struct IsocastHostTarget {
  /**
   * `sizeof(IsocastHostTarget)`.
   */
  uint32_t struct_size;
  /**
   * An `R8G8B8A8_UNORM` storage image view: the colour.
   */
  VkImageView color;
  /**
   * An `R32_SFLOAT` storage image view: world distance to the hit, +inf for a miss.
   */
  VkImageView depth;
  /**
   * An `R32G32B32A32_SFLOAT` view for `output_premultiplied`, else 0 (VK_NULL_HANDLE).
   */
  VkImageView premultiplied;
  /**
   * Width of the images.
   */
  uint32_t width;
  /**
   * Height of the images.
   */
  uint32_t height;
} IsocastHostTarget;

/**
 * A volume in the caller's memory (copied by `isocast_volume_from_memory`).
 */
typedef struct IsocastVolumeDesc {
  /**
   * `sizeof(IsocastVolumeDesc)`.
   */
  uint32_t struct_size;
  /**
   * `ISOCAST_VOXEL_*`.
   */
  uint32_t voxel_type;
  /**
   * Samples along x, y, z.
   */
  uint32_t dims[3];
  /**
   * Sample spacing (world units) when `has_index_to_world` is 0.
   */
  float spacing[3];
  /**
   * The samples, x fastest, native byte order.
   */
  const void *data;
  /**
   * Bytes at `data`: the product of `dims` times the bytes per sample.
   */
  uint64_t data_bytes;
  /**
   * 1: `index_to_world` places the samples (oblique or sheared grids included).
   */
  uint32_t has_index_to_world;
  /**
   * Rows of the 3×4 index→world affine, row-major: `[direction·spacing | origin]`.
   */
  double index_to_world[12];
} IsocastVolumeDesc;

/**
 * How to read a headerless raw file (`isocast_volume_from_file_with`; formats with a
 * header ignore it), as the CLI's `--dims --type --endian --spacing` say it. Zeroed
 * fields take the file name's (`name_256x256x128_uint8.raw`) or the defaults.
 */
typedef struct IsocastRawOptions {
  /**
   * `sizeof(IsocastRawOptions)`.
   */
  uint32_t struct_size;
  /**
   * Samples along x, y, z; all 0: from the file name.
   */
  uint32_t dims[3];
  /**
   * 1: `voxel_type` holds the sample type; 0: from the file name, else u8.
   */
  uint32_t has_voxel_type;
  /**
   * `ISOCAST_VOXEL_*` when `has_voxel_type` is 1.
   */
  uint32_t voxel_type;
  /**
   * 1: multi-byte samples are big-endian; 0: little-endian.
   */
  uint32_t big_endian;
  /**
   * Spacing (world units); all 0: the file's, or 1.
   */
  float spacing[3];
} IsocastRawOptions;

/**
 * What a volume is (`isocast_volume_info`).
 */
typedef struct IsocastVolumeInfo {
  /**
   * `sizeof(IsocastVolumeInfo)`.
   */
  uint32_t struct_size;
  /**
   * Samples along x, y, z.
   */
  uint32_t dims[3];
  /**
   * `ISOCAST_VOXEL_*`.
   */
  uint32_t voxel_type;
  /**
   * Spacing (world units).
   */
  float spacing[3];
  /**
   * Smallest and largest sample value.
   */
  double min;
  /**
   * Largest sample value.
   */
  double max;
  /**
   * Rows of the index→world affine, `[direction·spacing | origin]`.
   */
  double index_to_world[12];
} IsocastVolumeInfo;

#ifdef __cplusplus
extern "C" {
#endif // __cplusplus

/**
 * Creates the compositor's passes (submits nothing).
 *
 * # Safety
 * `ctx` is NULL or live; `out` is NULL or writable.
 */
int32_t isocast_compositor_create(const struct IsocastContext *ctx, struct IsocastCompositor **out);

/**
 * Records the pass that turns the host's depth (a sampled depth view, read-only
 * optimal) into the ray limit `isocast_record` reads (an `R32_SFLOAT` storage view,
 * `GENERAL`), for `renderer`'s current frame. Contract: the Rust
 * `DepthCompositor::record_ray_limit`'s.
 *
 * # Safety
 * As for the Rust method; pointers are NULL or valid.
 */
int32_t isocast_compositor_record_ray_limit(struct IsocastCompositor *compositor,
                                            const struct IsocastRenderer *renderer,
                                            VkCommandBuffer cmd,
                                            VkImageView host_depth,
                                            VkImageView ray_limit,
                                            const struct IsocastCamera *camera,
                                            const struct IsocastHostProjection *projection);

/**
 * Records the pass that turns isocast's depth (`IsocastHostTarget.depth`) into the
 * host's NDC depth in `host_depth` (an `R32_SFLOAT` storage view, `GENERAL`), for
 * `renderer`'s current frame. Contract: the Rust `DepthCompositor::record_depth_to_host`'s.
 *
 * # Safety
 * As for the Rust method; pointers are NULL or valid.
 */
int32_t isocast_compositor_record_depth_to_host(struct IsocastCompositor *compositor,
                                                const struct IsocastRenderer *renderer,
                                                VkCommandBuffer cmd,
                                                VkImageView ray_depth,
                                                VkImageView host_depth,
                                                const struct IsocastCamera *camera,
                                                const struct IsocastHostProjection *projection);

/**
 * Records the pass that composites isocast's premultiplied colour over the host's
 * `R8G8B8A8_UNORM` storage image in place (`C + (1 − A)·host`), for `renderer`'s current
 * frame. Contract: the Rust `DepthCompositor::record_over_host`'s.
 *
 * # Safety
 * As for the Rust method; pointers are NULL or valid.
 */
int32_t isocast_compositor_record_over_host(struct IsocastCompositor *compositor,
                                            const struct IsocastRenderer *renderer,
                                            VkCommandBuffer cmd,
                                            VkImageView premultiplied,
                                            VkImageView host_color,
                                            uint32_t width,
                                            uint32_t height);

/**
 * Destroys a compositor (NULL: nothing), waiting for the frames it recorded into.
 *
 * # Safety
 * `compositor` is NULL or a compositor from this library, not used again.
 */
void isocast_compositor_destroy(struct IsocastCompositor *compositor);

/**
 * The host projection a host that draws with a standard perspective (depth 0 at `near`,
 * 1 at `far`, `LESS` test, cleared to 1) uses for `camera` at `width`×`height`: what the
 * compositor passes need, as the Rust `HostProjection::perspective` computes it.
 *
 * # Safety
 * `camera` is NULL or valid; `out` is NULL or writable.
 */
int32_t isocast_host_projection_perspective(const struct IsocastCamera *camera,
                                            uint32_t width,
                                            uint32_t height,
                                            float near,
                                            float far,
                                            struct IsocastHostProjection *out);

/**
 * Creates a context on a device of isocast's own (headless, no window system).
 * `device_name`: NULL for the best device, else a substring of the device's name (as
 * `isocast devices` lists them). `validation`: 1 to enable the Khronos validation layer
 * (synchronization validation included), 0 not to. Thread-safe.
 *
 * # Safety
 * `device_name` is NULL or a NUL-terminated string; `out` is NULL or writable.
 */
int32_t isocast_context_create(const char *device_name,
                               uint32_t validation,
                               struct IsocastContext **out);

/**
 * Wraps a host's own Vulkan objects (isocast destroys none of them): the instance
 * (Vulkan 1.2 or later), its physical device, a device made on it with the
 * `timelineSemaphore` feature enabled, and a queue with compute. isocast loads the
 * Vulkan functions from the process's loader (`libvulkan.so.1`). Thread-safe.
 *
 * # Safety
 * `handles` is NULL or valid; its objects are valid, belong together and outlive the
 * context and everything made from it; the host synchronizes its own use of the queue
 * with isocast's calls that submit (see the README's list); `out` is NULL or writable.
 */
int32_t isocast_context_from_raw(const struct IsocastHostHandles *handles,
                                 struct IsocastContext **out);

/**
 * The device's name (valid while the context lives), or NULL for a NULL context.
 *
 * # Safety
 * `ctx` is NULL or a live context.
 */
const char *isocast_context_device_name(const struct IsocastContext *ctx);

/**
 * Destroys a context (NULL: nothing). Renderers and compositors made from it keep its
 * device alive until they are destroyed too.
 *
 * # Safety
 * `ctx` is NULL or a context from this library, not used again.
 */
void isocast_context_destroy(struct IsocastContext *ctx);

/**
 * How many validation-layer errors and warnings the context's device has reported so
 * far (the first message is `isocast_last_error()`'s text after this call when there
 * are any). `ISOCAST_ERROR_INVALID_ARGUMENT` when the context was made without
 * validation (a host's own device reports to the host's messenger).
 *
 * # Safety
 * `ctx` is NULL or live; `count` is NULL or writable.
 */
int32_t isocast_context_validation_count(const struct IsocastContext *ctx, uint64_t *count);

/**
 * Fills `settings` with isocast's defaults and sets its `struct_size`.
 *
 * # Safety
 * `settings` is NULL or writable.
 */
int32_t isocast_settings_init(struct IsocastSettings *settings);

/**
 * The camera `isocast render` uses by default for `volume`: framing its world box with
 * a vertical field of view of `fov_y_deg` degrees.
 *
 * # Safety
 * `volume` is NULL or live; `camera` is NULL or writable.
 */
int32_t isocast_camera_framing(const struct IsocastVolume *volume,
                               float fov_y_deg,
                               struct IsocastCamera *camera);

/**
 * Creates a renderer on `ctx` (submits to the context's queue and waits). A renderer is
 * used by one thread at a time.
 *
 * # Safety
 * `ctx` is NULL or live; `out` is NULL or writable.
 */
int32_t isocast_renderer_create(const struct IsocastContext *ctx, struct IsocastRenderer **out);

/**
 * Uploads `volume` and builds its skipping structures (submits and waits; waits first
 * for frames recorded into host command buffers). The volume may be destroyed after.
 *
 * # Safety
 * `renderer` and `volume` are NULL or live.
 */
int32_t isocast_renderer_set_volume(struct IsocastRenderer *renderer,
                                    const struct IsocastVolume *volume);

/**
 * Renders one frame into isocast's own images and reads it back into `image`'s buffers
 * (submits and waits). `image.rgba` must hold width·height·4 bytes; `image.depth`, when
 * not NULL, width·height floats.
 *
 * # Safety
 * Pointers are NULL or valid; `image`'s buffers writable for their stated sizes.
 */
int32_t isocast_render(struct IsocastRenderer *renderer,
                       const struct IsocastCamera *camera,
                       const struct IsocastSettings *settings,
                       struct IsocastImage *image);

/**
 * What the ray through pixel (x, y) of `isocast_render(camera, settings)` hits first
 * (submits and waits). `pick.hit` is 0 where it hits nothing.
 *
 * # Safety
 * Pointers are NULL or valid; `pick` writable with `struct_size` set.
 */
int32_t isocast_pick(struct IsocastRenderer *renderer,
                     const struct IsocastCamera *camera,
                     const struct IsocastSettings *settings,
                     uint32_t x,
                     uint32_t y,
                     struct IsocastPick *pick);

/**
 * Begins a frame the host records isocast into: its ticket's timeline semaphore and
 * value, which the frame's submission must signal (`VkTimelineSemaphoreSubmitInfo`).
 * The following `isocast_record*` and compositor calls belong to this frame. Waits only
 * when more frames than `ISOCAST_RECORD_SLOTS` are in flight.
 *
 * # Safety
 * Pointers are NULL or valid.
 */
int32_t isocast_begin_frame(struct IsocastRenderer *renderer,
                            VkSemaphore *semaphore,
                            uint64_t *value);

/**
 * Records the ray cast of the current frame (`isocast_begin_frame`) into the host's
 * command buffer, writing `target`'s images; rays end at `ray_limit` (an `R32_SFLOAT`
 * storage view, as the compositor writes it) unless it is 0. Submits nothing; the
 * contract (layouts, barriers, lifetimes) is the Rust `Renderer::record`'s.
 *
 * # Safety
 * As for the Rust `Renderer::record_with_ray_limit`: `cmd` is recording, on this
 * context's device and a compute queue family; the views are valid with the formats,
 * sizes, usages and layouts stated; the frame's submission signals the ticket.
 */
int32_t isocast_record(struct IsocastRenderer *renderer,
                       VkCommandBuffer cmd,
                       const struct IsocastHostTarget *target,
                       VkImageView ray_limit,
                       const struct IsocastCamera *camera,
                       const struct IsocastSettings *settings,
                       uint32_t timed);

/**
 * GPU time in ms of the dispatch recorded `back` frames before the last one (0: the
 * last), waiting for that frame's ticket; -1 if it was untimed or its slot reused.
 *
 * # Safety
 * Pointers are NULL or valid.
 */
int32_t isocast_recorded_gpu_time(const struct IsocastRenderer *renderer,
                                  uint32_t back,
                                  double *ms);

/**
 * Destroys a renderer (NULL: nothing), waiting for its own work and for the frames
 * recorded into host command buffers.
 *
 * # Safety
 * `renderer` is NULL or a renderer from this library, not used again.
 */
void isocast_renderer_destroy(struct IsocastRenderer *renderer);

/**
 * The calling thread's message for the last failed call (empty after a successful
 * one), valid until the thread's next isocast call. Never NULL.
 */
const char *isocast_last_error(void);

/**
 * The library's version, e.g. "0.1.0" (static; never NULL).
 */
const char *isocast_version(void);

/**
 * Copies a volume from memory. The samples are `desc.dims` x-fastest values of
 * `desc.voxel_type` in native byte order; placed by `index_to_world` when
 * `has_index_to_world` is 1, else axis-aligned at the origin with `spacing`.
 * Thread-safe.
 *
 * # Safety
 * `desc` is NULL or valid, with `data` NULL or readable for `data_bytes` bytes; `out`
 * is NULL or writable.
 */
int32_t isocast_volume_from_memory(const struct IsocastVolumeDesc *desc,
                                   struct IsocastVolume **out);

/**
 * Reads a volume file: NRRD, NIfTI, MetaImage, a DICOM file or series folder, or a raw
 * file whose name gives its dims and type (`name_256x256x128_uint8.raw`), as
 * `isocast render --volume` does. Thread-safe.
 *
 * # Safety
 * `path` is NULL or a NUL-terminated string; `out` is NULL or writable.
 */
int32_t isocast_volume_from_file(const char *path, struct IsocastVolume **out);

/**
 * `isocast_volume_from_file` for a headerless raw file described by `raw` (dims, type,
 * byte order, spacing, as the CLI's flags give them; NULL: from the file name). Other
 * formats ignore `raw`. Thread-safe.
 *
 * # Safety
 * `path` is NULL or a NUL-terminated string; `raw` is NULL or valid; `out` is NULL or
 * writable.
 */
int32_t isocast_volume_from_file_with(const char *path,
                                      const struct IsocastRawOptions *raw,
                                      struct IsocastVolume **out);

/**
 * What a volume is: grid, type, spacing, value range, placement.
 *
 * # Safety
 * `volume` is NULL or live; `info` is NULL or writable with `struct_size` set.
 */
int32_t isocast_volume_info(const struct IsocastVolume *volume, struct IsocastVolumeInfo *info);

/**
 * Destroys a volume (NULL: nothing). Renderers it was set on keep their GPU copy.
 *
 * # Safety
 * `volume` is NULL or a volume from this library, not used again.
 */
void isocast_volume_destroy(struct IsocastVolume *volume);

#ifdef __cplusplus
}  // extern "C"
#endif  // __cplusplus

#endif  /* ISOCAST_H */
