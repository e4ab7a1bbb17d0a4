/* A headless C host of isocast's C API: reads a volume file, renders one frame on a
 * device of isocast's own, and writes the frame's RGBA8 and float depth as raw files
 * (and a PPM beside the RGBA for a quick look).
 *
 *   render VOLUME WIDTH HEIGHT OUT.rgba OUT.depth
 *
 * ISOCAST_VALIDATION=1 turns the Khronos validation layer on; the program then fails if
 * the layer reported anything. tests/capi.rs compares the files with the Rust
 * library's frame of the same settings. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "isocast.h"

static int failed(int32_t status, const char *what) {
    if (status == ISOCAST_OK) {
        return 0;
    }
    fprintf(stderr, "%s: status %d: %s\n", what, (int)status, isocast_last_error());
    return 1;
}

static int write_file(const char *path, const void *data, size_t bytes) {
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        perror(path);
        return 1;
    }
    int bad = fwrite(data, 1, bytes, f) != bytes;
    bad |= fclose(f) != 0;
    if (bad) {
        perror(path);
    }
    return bad;
}

static int write_ppm(const char *rgba_path, const uint8_t *rgba, uint32_t w, uint32_t h) {
    char path[4096];
    snprintf(path, sizeof path, "%s.ppm", rgba_path);
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        perror(path);
        return 1;
    }
    fprintf(f, "P6\n%u %u\n255\n", w, h);
    for (size_t i = 0; i < (size_t)w * h; i++) {
        fwrite(rgba + 4 * i, 1, 3, f);
    }
    return fclose(f) != 0;
}

int main(int argc, char **argv) {
    if (argc != 6) {
        fprintf(stderr, "usage: %s VOLUME WIDTH HEIGHT OUT.rgba OUT.depth\n", argv[0]);
        return 2;
    }
    uint32_t width = (uint32_t)strtoul(argv[2], NULL, 10);
    uint32_t height = (uint32_t)strtoul(argv[3], NULL, 10);
    const char *env = getenv("ISOCAST_VALIDATION");
    uint32_t validation = env != NULL && strcmp(env, "1") == 0;

    IsocastContext *ctx = NULL;
    IsocastVolume *volume = NULL;
    IsocastRenderer *renderer = NULL;
    uint8_t *rgba = NULL;
    float *depth = NULL;
    int bad = failed(isocast_context_create(NULL, validation, &ctx), "context");
    bad = bad || failed(isocast_volume_from_file(argv[1], &volume), argv[1]);
    bad = bad || failed(isocast_renderer_create(ctx, &renderer), "renderer");
    bad = bad || failed(isocast_renderer_set_volume(renderer, volume), "set_volume");

    IsocastSettings settings;
    IsocastCamera camera;
    IsocastImage image;
    if (!bad) {
        bad = failed(isocast_settings_init(&settings), "settings");
        settings.width = width;
        settings.height = height;
        settings.iso = 128.0f;
        settings.method = ISOCAST_METHOD_PARKER;
        settings.bisections = 10;
        settings.normals = ISOCAST_NORMALS_CENTRAL4;
        bad = bad || failed(isocast_camera_framing(volume, 35.0f, &camera), "camera");
        size_t pixels = (size_t)width * height;
        rgba = malloc(pixels * 4);
        depth = malloc(pixels * sizeof(float));
        memset(&image, 0, sizeof image);
        image.struct_size = sizeof image;
        image.rgba = rgba;
        image.rgba_bytes = pixels * 4;
        image.depth = depth;
        image.depth_count = pixels;
        bad = bad || rgba == NULL || depth == NULL;
        bad = bad || failed(isocast_render(renderer, &camera, &settings, &image), "render");
        bad = bad || write_file(argv[4], rgba, pixels * 4);
        bad = bad || write_file(argv[5], depth, pixels * sizeof(float));
        bad = bad || write_ppm(argv[4], rgba, width, height);
    }
    /* Any order, NULL included. */
    isocast_volume_destroy(volume);
    isocast_renderer_destroy(renderer);
    if (!bad && validation) {
        uint64_t messages = 0;
        bad = failed(isocast_context_validation_count(ctx, &messages), "validation");
        if (messages != 0) {
            fprintf(stderr, "validation reported %llu message(s), the first: %s\n",
                    (unsigned long long)messages, isocast_last_error());
            bad = 1;
        }
    }
    if (!bad) {
        printf("wrote %s and %s: %ux%u on %s, GPU %.2f ms%s\n", argv[4], argv[5], width,
               height, isocast_context_device_name(ctx), image.gpu_ms,
               validation ? "; validation silent" : "");
    }
    isocast_context_destroy(ctx);
    free(rgba);
    free(depth);
    return bad;
}
