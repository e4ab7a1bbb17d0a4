/* Bad input through every entry point of isocast's C API: each call gets the status it
 * should and a message, nothing crashes; then 200 create/render/destroy cycles, with the
 * resident set measured after 20 and after 200 (it must stay flat).
 *
 *   bad_input MISSING_FILE SCRATCH_DIR
 *
 * SCRATCH_DIR receives a sparse 256 GiB raw file (no disk blocks): a volume over any
 * device's memory budget, refused before anything is allocated.
 *
 * Prints "all checks passed" and exits 0, or names each failed check and exits 1. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "isocast.h"

static int failures = 0;

static void expect(int32_t got, int32_t want, const char *what) {
    const char *message = isocast_last_error();
    if (got != want) {
        printf("FAILED %s: status %d, expected %d (%s)\n", what, (int)got, (int)want, message);
        failures++;
    } else if (want != ISOCAST_OK && (message == NULL || message[0] == '\0')) {
        printf("FAILED %s: status %d but no message\n", what, (int)got);
        failures++;
    } else if (want != ISOCAST_OK) {
        printf("ok %s: %s\n", what, message);
    }
}

static long resident_kib(void) {
    FILE *f = fopen("/proc/self/statm", "r");
    long pages = 0, resident = 0;
    if (f == NULL || fscanf(f, "%ld %ld", &pages, &resident) != 2) {
        resident = -1;
    }
    if (f != NULL) {
        fclose(f);
    }
    return resident * 4;
}

#define N 16

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: %s MISSING_FILE SCRATCH_DIR\n", argv[0]);
        return 2;
    }
    const char *env = getenv("ISOCAST_VALIDATION");
    uint32_t validation = env != NULL && strcmp(env, "1") == 0;

    /* Contexts. */
    IsocastContext *ctx = NULL;
    expect(isocast_context_create(NULL, 0, NULL), ISOCAST_ERROR_NULL_POINTER, "context out NULL");
    expect(isocast_context_create(NULL, 7, &ctx), ISOCAST_ERROR_INVALID_ARGUMENT, "validation 7");
    expect(isocast_context_create("no such device", 0, &ctx), ISOCAST_ERROR_DEVICE,
           "unknown device");
    expect(isocast_context_from_raw(NULL, &ctx), ISOCAST_ERROR_NULL_POINTER, "host handles NULL");
    IsocastHostHandles handles;
    memset(&handles, 0, sizeof handles);
    expect(isocast_context_from_raw(&handles, &ctx), ISOCAST_ERROR_STRUCT_SIZE,
           "host handles size 0");
    handles.struct_size = sizeof handles;
    expect(isocast_context_from_raw(&handles, &ctx), ISOCAST_ERROR_NULL_POINTER,
           "host handles NULL instance");
    expect(isocast_context_create(NULL, validation, &ctx), ISOCAST_OK, "context");
    if (ctx == NULL) {
        printf("FAILED: no context, stopping\n");
        return 1;
    }

    /* Volumes. */
    IsocastVolume *volume = NULL;
    expect(isocast_volume_from_file(NULL, &volume), ISOCAST_ERROR_NULL_POINTER, "path NULL");
    expect(isocast_volume_from_file(argv[1], &volume), ISOCAST_ERROR_IO, "missing file");
    expect(isocast_volume_from_memory(NULL, &volume), ISOCAST_ERROR_NULL_POINTER, "desc NULL");
    static uint8_t samples[N * N * N];
    for (int i = 0; i < N * N * N; i++) {
        int x = i % N, y = i / N % N, z = i / (N * N);
        double d = sqrt((x - 7.5) * (x - 7.5) + (y - 7.5) * (y - 7.5) + (z - 7.5) * (z - 7.5));
        samples[i] = (uint8_t)(d < 6.0 ? 200 : 20);
    }
    IsocastVolumeDesc desc;
    memset(&desc, 0, sizeof desc);
    expect(isocast_volume_from_memory(&desc, &volume), ISOCAST_ERROR_STRUCT_SIZE, "desc size 0");
    desc.struct_size = sizeof desc;
    desc.voxel_type = 9;
    desc.dims[0] = desc.dims[1] = desc.dims[2] = N;
    desc.spacing[0] = desc.spacing[1] = desc.spacing[2] = 1.0f;
    desc.data = samples;
    desc.data_bytes = sizeof samples;
    expect(isocast_volume_from_memory(&desc, &volume), ISOCAST_ERROR_INVALID_ARGUMENT,
           "voxel type 9");
    desc.voxel_type = ISOCAST_VOXEL_U16;
    expect(isocast_volume_from_memory(&desc, &volume), ISOCAST_ERROR_BAD_VOLUME,
           "bytes for u8 given as u16");
    desc.voxel_type = ISOCAST_VOXEL_U8;
    desc.data = NULL;
    expect(isocast_volume_from_memory(&desc, &volume), ISOCAST_ERROR_NULL_POINTER, "data NULL");
    desc.data = samples;
    desc.spacing[1] = -1.0f;
    expect(isocast_volume_from_memory(&desc, &volume), ISOCAST_ERROR_BAD_VOLUME,
           "negative spacing");
    desc.spacing[1] = 1.0f;
    desc.dims[0] = desc.dims[1] = desc.dims[2] = 4000000000u;
    expect(isocast_volume_from_memory(&desc, &volume), ISOCAST_ERROR_BAD_VOLUME,
           "dims whose bytes overflow");
    desc.dims[0] = desc.dims[1] = desc.dims[2] = N;
    expect(isocast_volume_from_memory(&desc, &volume), ISOCAST_OK, "volume");
    IsocastVolumeInfo info;
    info.struct_size = 3;
    expect(isocast_volume_info(volume, &info), ISOCAST_ERROR_STRUCT_SIZE, "info size 3");
    info.struct_size = sizeof info;
    expect(isocast_volume_info(volume, &info), ISOCAST_OK, "info");
    if (info.min != 20.0 || info.max != 200.0 || info.dims[0] != N) {
        printf("FAILED info: range [%g, %g], dims %u\n", info.min, info.max, info.dims[0]);
        failures++;
    }

    /* A headerless raw file described by IsocastRawOptions, as the CLI's flags do. */
    char plain[4096];
    snprintf(plain, sizeof plain, "%s/plain.bin", argv[2]);
    FILE *raw_file = fopen(plain, "wb");
    if (raw_file == NULL || fwrite(samples, 1, sizeof samples, raw_file) != sizeof samples ||
        fclose(raw_file) != 0) {
        printf("FAILED: could not write %s\n", plain);
        failures++;
    } else {
        IsocastVolume *from_raw = NULL;
        IsocastRawOptions raw;
        memset(&raw, 0, sizeof raw);
        raw.struct_size = sizeof raw;
        raw.dims[0] = N;
        raw.dims[2] = N;
        expect(isocast_volume_from_file_with(plain, &raw, &from_raw),
               ISOCAST_ERROR_INVALID_ARGUMENT, "raw dims with a zero");
        raw.dims[1] = N;
        raw.has_voxel_type = 1;
        raw.voxel_type = ISOCAST_VOXEL_U16;
        expect(isocast_volume_from_file_with(plain, &raw, &from_raw), ISOCAST_ERROR_BAD_VOLUME,
               "raw file too short for u16");
        raw.voxel_type = ISOCAST_VOXEL_U8;
        expect(isocast_volume_from_file_with(plain, &raw, &from_raw), ISOCAST_OK, "raw file");
        IsocastVolumeInfo raw_info = {.struct_size = sizeof raw_info};
        expect(isocast_volume_info(from_raw, &raw_info), ISOCAST_OK, "raw file info");
        if (raw_info.max != 200.0 || raw_info.dims[1] != N) {
            printf("FAILED raw file info: max %g, dims %u\n", raw_info.max, raw_info.dims[1]);
            failures++;
        }
        isocast_volume_destroy(from_raw);
        remove(plain);
    }

    /* Renderers and frames. */
    IsocastRenderer *renderer = NULL;
    expect(isocast_renderer_create(NULL, &renderer), ISOCAST_ERROR_NULL_POINTER, "ctx NULL");
    expect(isocast_renderer_create(ctx, &renderer), ISOCAST_OK, "renderer");
    IsocastSettings settings;
    expect(isocast_settings_init(NULL), ISOCAST_ERROR_NULL_POINTER, "settings NULL");
    isocast_settings_init(&settings);
    settings.width = settings.height = 32;
    settings.iso = 100.0f;
    IsocastCamera camera;
    expect(isocast_camera_framing(volume, 0.0f, &camera), ISOCAST_ERROR_INVALID_ARGUMENT,
           "fov 0");
    isocast_camera_framing(volume, 30.0f, &camera);
    static uint8_t rgba[32 * 32 * 4];
    IsocastImage image;
    memset(&image, 0, sizeof image);
    image.struct_size = sizeof image;
    image.rgba = rgba;
    image.rgba_bytes = sizeof rgba;
    expect(isocast_render(renderer, &camera, &settings, &image), ISOCAST_ERROR_INVALID_ARGUMENT,
           "render before set_volume");
    expect(isocast_renderer_set_volume(renderer, NULL), ISOCAST_ERROR_NULL_POINTER, "volume NULL");
    expect(isocast_renderer_set_volume(renderer, volume), ISOCAST_OK, "set_volume");
    IsocastSettings wrong = settings;
    wrong.struct_size = 8;
    expect(isocast_render(renderer, &camera, &wrong, &image), ISOCAST_ERROR_STRUCT_SIZE,
           "settings size 8");
    wrong = settings;
    wrong.method = 42;
    expect(isocast_render(renderer, &camera, &wrong, &image), ISOCAST_ERROR_INVALID_ARGUMENT,
           "method 42");
    wrong = settings;
    wrong.width = 0;
    expect(isocast_render(renderer, &camera, &wrong, &image), ISOCAST_ERROR_INVALID_ARGUMENT,
           "width 0");
    wrong = settings;
    wrong.surface_count = 99;
    expect(isocast_render(renderer, &camera, &wrong, &image), ISOCAST_ERROR_INVALID_ARGUMENT,
           "99 surfaces");
    wrong = settings;
    wrong.iso = NAN;
    expect(isocast_render(renderer, &camera, &wrong, &image), ISOCAST_ERROR_INVALID_ARGUMENT,
           "iso NaN");
    IsocastCamera bad_camera = camera;
    bad_camera.struct_size = 0;
    expect(isocast_render(renderer, &bad_camera, &settings, &image), ISOCAST_ERROR_STRUCT_SIZE,
           "camera size 0");
    image.rgba_bytes = 100;
    expect(isocast_render(renderer, &camera, &settings, &image), ISOCAST_ERROR_INVALID_ARGUMENT,
           "rgba too small");
    image.rgba_bytes = sizeof rgba;
    image.rgba = NULL;
    expect(isocast_render(renderer, &camera, &settings, &image), ISOCAST_ERROR_NULL_POINTER,
           "rgba NULL");
    image.rgba = rgba;
    expect(isocast_render(renderer, &camera, &settings, &image), ISOCAST_OK, "render");
    IsocastPick pick;
    pick.struct_size = sizeof pick;
    expect(isocast_pick(renderer, &camera, &settings, 32, 0, &pick),
           ISOCAST_ERROR_INVALID_ARGUMENT, "pick outside the image");
    expect(isocast_pick(renderer, &camera, &settings, 16, 16, &pick), ISOCAST_OK, "pick");
    if (pick.hit != 1 || fabs(pick.value - 100.0) > 1.0) {
        printf("FAILED pick: hit %u value %g\n", pick.hit, pick.value);
        failures++;
    }
    IsocastHostTarget target;
    memset(&target, 0, sizeof target);
    target.struct_size = sizeof target;
    expect(isocast_record(renderer, NULL, &target, 0, &camera, &settings, 0),
           ISOCAST_ERROR_NULL_POINTER, "record into NULL");
    VkSemaphore semaphore;
    expect(isocast_begin_frame(renderer, &semaphore, NULL), ISOCAST_ERROR_NULL_POINTER,
           "begin_frame value NULL");
    double ms = 0.0;
    expect(isocast_recorded_gpu_time(renderer, 0, &ms), ISOCAST_OK, "gpu time of no frame");
    if (ms != -1.0) {
        printf("FAILED gpu time of no frame: %g\n", ms);
        failures++;
    }
    IsocastCompositor *compositor = NULL;
    expect(isocast_compositor_create(ctx, &compositor), ISOCAST_OK, "compositor");
    expect(isocast_compositor_record_over_host(compositor, renderer, NULL, 0, 0, 1, 1),
           ISOCAST_ERROR_INVALID_ARGUMENT, "compositor before begin_frame");

    /* A volume over the device's memory budget: a sparse raw file of 16384 x 16384 x 1024
     * u8 samples (left in the file, read only while uploading). */
    char big[4096];
    snprintf(big, sizeof big, "%s/big_16384x16384x1024_uint8.raw", argv[2]);
    FILE *f = fopen(big, "wb");
    if (f == NULL || fseek(f, 16384L * 16384L * 1024L - 1, SEEK_SET) != 0 || fputc(0, f) == EOF ||
        fclose(f) != 0) {
        printf("FAILED: could not write the sparse file %s\n", big);
        failures++;
    } else {
        IsocastVolume *huge = NULL;
        expect(isocast_volume_from_file(big, &huge), ISOCAST_OK, "sparse volume file");
        expect(isocast_renderer_set_volume(renderer, huge), ISOCAST_ERROR_OVER_LIMIT,
               "a volume over the memory budget");
        isocast_volume_destroy(huge);
        remove(big);
        /* The renderer still renders the volume it had before. */
        expect(isocast_renderer_set_volume(renderer, volume), ISOCAST_OK, "set_volume again");
        expect(isocast_render(renderer, &camera, &settings, &image), ISOCAST_OK, "render again");
    }

    /* Destroy in an order other than creation's, and NULLs. */
    isocast_context_destroy(NULL);
    isocast_volume_destroy(NULL);
    isocast_renderer_destroy(NULL);
    isocast_compositor_destroy(NULL);
    isocast_volume_destroy(volume);
    isocast_compositor_destroy(compositor);
    isocast_renderer_destroy(renderer);

    /* 200 cycles: memory must not grow. */
    long after_warmup = 0;
    for (int cycle = 0; cycle < 200; cycle++) {
        IsocastVolume *v = NULL;
        IsocastRenderer *r = NULL;
        int bad = isocast_volume_from_memory(&desc, &v) != ISOCAST_OK;
        bad = bad || isocast_renderer_create(ctx, &r) != ISOCAST_OK;
        bad = bad || isocast_renderer_set_volume(r, v) != ISOCAST_OK;
        bad = bad || isocast_render(r, &camera, &settings, &image) != ISOCAST_OK;
        isocast_renderer_destroy(r);
        isocast_volume_destroy(v);
        if (bad) {
            printf("FAILED cycle %d: %s\n", cycle, isocast_last_error());
            failures++;
            break;
        }
        if (cycle == 19) {
            after_warmup = resident_kib();
        }
    }
    long after_all = resident_kib();
    printf("resident set: %ld KiB after 20 cycles, %ld KiB after 200\n", after_warmup,
           after_all);
    if (after_all - after_warmup > 8 * 1024) {
        printf("FAILED: the resident set grew by %ld KiB over 180 cycles\n",
               after_all - after_warmup);
        failures++;
    }
    if (validation) {
        uint64_t messages = 0;
        isocast_context_validation_count(ctx, &messages);
        if (messages != 0) {
            printf("FAILED validation: %llu message(s), the first: %s\n",
                   (unsigned long long)messages, isocast_last_error());
            failures++;
        }
    }
    isocast_context_destroy(ctx);
    if (failures == 0) {
        printf("all checks passed\n");
    }
    return failures != 0;
}
