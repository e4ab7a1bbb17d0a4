/* A C host application that owns its Vulkan instance, device, queue and images and
 * embeds isocast through the C API: it draws a triangle of its own with a depth buffer,
 * turns that depth into the rays' limit (isocast's compositor), records isocast's ray
 * cast into its command buffer, and composites the two by depth: isocast's colour where
 * its surface is nearer than the triangle (or where there is no triangle), the
 * triangle's where it is nearer. One frame, one submission that signals the frame's
 * ticket; then it writes the composite (RGBA8, and a PPM of it beside), isocast's depth
 * and the ray limit as raw files.
 *
 *   embed VOLUME WIDTH HEIGHT OUT.rgba OUT.depth OUT.limit
 *
 * ISOCAST_VALIDATION=1 turns the Khronos validation layer (synchronization validation
 * included) on for the host's instance; the program fails if it reported anything.
 * tests/capi.rs checks the files against the Rust library's render of the same frame.
 * The triangle's shaders are SPIR-V compiled from the GLSL quoted above each array. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "isocast.h"

#define CHECK_VK(call)                                                                 \
    do {                                                                               \
        VkResult result_ = (call);                                                     \
        if (result_ != VK_SUCCESS) {                                                   \
            fprintf(stderr, "%s:%d: %s failed: %d\n", __FILE__, __LINE__, #call,       \
                    (int)result_);                                                     \
            exit(1);                                                                   \
        }                                                                              \
    } while (0)

#define CHECK_ISOCAST(call)                                                            \
    do {                                                                               \
        int32_t status_ = (call);                                                      \
        if (status_ != ISOCAST_OK) {                                                   \
            fprintf(stderr, "%s:%d: %s: status %d: %s\n", __FILE__, __LINE__, #call,   \
                    (int)status_, isocast_last_error());                               \
            exit(1);                                                                   \
        }                                                                              \
    } while (0)

/* layout(push_constant) uniform Triangle { mat4 clip_from_world; vec4 corners[3];
 *                                          vec4 color; } pc;
 * void main() { gl_Position = pc.clip_from_world * vec4(pc.corners[gl_VertexIndex].xyz, 1.0); }
 *
 * and the fragment shader, with the same block:
 * layout(location = 0) out vec4 color;  void main() { color = pc.color; } */
static const uint32_t vertex_spirv[241] = {
    0x07230203, 0x00010000, 0x000d000b, 0x0000002a, 0x00000000, 0x00020011,
    0x00000001, 0x0006000b, 0x00000001, 0x4c534c47, 0x6474732e, 0x3035342e,
    0x00000000, 0x0003000e, 0x00000000, 0x00000001, 0x0007000f, 0x00000000,
    0x00000004, 0x6e69616d, 0x00000000, 0x0000000d, 0x0000001b, 0x00050048,
    0x0000000b, 0x00000000, 0x0000000b, 0x00000000, 0x00050048, 0x0000000b,
    0x00000001, 0x0000000b, 0x00000001, 0x00050048, 0x0000000b, 0x00000002,
    0x0000000b, 0x00000003, 0x00050048, 0x0000000b, 0x00000003, 0x0000000b,
    0x00000004, 0x00030047, 0x0000000b, 0x00000002, 0x00040047, 0x00000012,
    0x00000006, 0x00000010, 0x00040048, 0x00000013, 0x00000000, 0x00000005,
    0x00050048, 0x00000013, 0x00000000, 0x00000023, 0x00000000, 0x00050048,
    0x00000013, 0x00000000, 0x00000007, 0x00000010, 0x00050048, 0x00000013,
    0x00000001, 0x00000023, 0x00000040, 0x00030047, 0x00000013, 0x00000002,
    0x00040047, 0x0000001b, 0x0000000b, 0x0000002a, 0x00020013, 0x00000002,
    0x00030021, 0x00000003, 0x00000002, 0x00030016, 0x00000006, 0x00000020,
    0x00040017, 0x00000007, 0x00000006, 0x00000004, 0x00040015, 0x00000008,
    0x00000020, 0x00000000, 0x0004002b, 0x00000008, 0x00000009, 0x00000001,
    0x0004001c, 0x0000000a, 0x00000006, 0x00000009, 0x0006001e, 0x0000000b,
    0x00000007, 0x00000006, 0x0000000a, 0x0000000a, 0x00040020, 0x0000000c,
    0x00000003, 0x0000000b, 0x0004003b, 0x0000000c, 0x0000000d, 0x00000003,
    0x00040015, 0x0000000e, 0x00000020, 0x00000001, 0x0004002b, 0x0000000e,
    0x0000000f, 0x00000000, 0x00040018, 0x00000010, 0x00000007, 0x00000004,
    0x0004002b, 0x00000008, 0x00000011, 0x00000003, 0x0004001c, 0x00000012,
    0x00000007, 0x00000011, 0x0004001e, 0x00000013, 0x00000010, 0x00000012,
    0x00040020, 0x00000014, 0x00000009, 0x00000013, 0x0004003b, 0x00000014,
    0x00000015, 0x00000009, 0x00040020, 0x00000016, 0x00000009, 0x00000010,
    0x0004002b, 0x0000000e, 0x00000019, 0x00000001, 0x00040020, 0x0000001a,
    0x00000001, 0x0000000e, 0x0004003b, 0x0000001a, 0x0000001b, 0x00000001,
    0x00040020, 0x0000001e, 0x00000009, 0x00000007, 0x0004002b, 0x00000006,
    0x00000022, 0x3f800000, 0x00040020, 0x00000028, 0x00000003, 0x00000007,
    0x00050036, 0x00000002, 0x00000004, 0x00000000, 0x00000003, 0x000200f8,
    0x00000005, 0x00050041, 0x00000016, 0x00000017, 0x00000015, 0x0000000f,
    0x0004003d, 0x00000010, 0x00000018, 0x00000017, 0x0004003d, 0x0000000e,
    0x0000001c, 0x0000001b, 0x00060041, 0x0000001e, 0x0000001f, 0x00000015,
    0x00000019, 0x0000001c, 0x0004003d, 0x00000007, 0x00000020, 0x0000001f,
    0x00050051, 0x00000006, 0x00000023, 0x00000020, 0x00000000, 0x00050051,
    0x00000006, 0x00000024, 0x00000020, 0x00000001, 0x00050051, 0x00000006,
    0x00000025, 0x00000020, 0x00000002, 0x00070050, 0x00000007, 0x00000026,
    0x00000023, 0x00000024, 0x00000025, 0x00000022, 0x00050091, 0x00000007,
    0x00000027, 0x00000018, 0x00000026, 0x00050041, 0x00000028, 0x00000029,
    0x0000000d, 0x0000000f, 0x0003003e, 0x00000029, 0x00000027, 0x000100fd,
    0x00010038,
};
static const uint32_t fragment_spirv[101] = {
    0x07230203, 0x00010000, 0x000d000b, 0x00000017, 0x00000000, 0x00020011,
    0x00000001, 0x0006000b, 0x00000001, 0x4c534c47, 0x6474732e, 0x3035342e,
    0x00000000, 0x0003000e, 0x00000000, 0x00000001, 0x0006000f, 0x00000004,
    0x00000004, 0x6e69616d, 0x00000000, 0x00000009, 0x00030010, 0x00000004,
    0x00000007, 0x00040047, 0x00000009, 0x0000001e, 0x00000000, 0x00050048,
    0x0000000e, 0x00000000, 0x00000023, 0x00000070, 0x00030047, 0x0000000e,
    0x00000002, 0x00020013, 0x00000002, 0x00030021, 0x00000003, 0x00000002,
    0x00030016, 0x00000006, 0x00000020, 0x00040017, 0x00000007, 0x00000006,
    0x00000004, 0x00040020, 0x00000008, 0x00000003, 0x00000007, 0x0004003b,
    0x00000008, 0x00000009, 0x00000003, 0x00040015, 0x0000000b, 0x00000020,
    0x00000000, 0x0003001e, 0x0000000e, 0x00000007, 0x00040020, 0x0000000f,
    0x00000009, 0x0000000e, 0x0004003b, 0x0000000f, 0x00000010, 0x00000009,
    0x00040020, 0x00000013, 0x00000009, 0x00000007, 0x0004002b, 0x0000000b,
    0x00000016, 0x00000000, 0x00050036, 0x00000002, 0x00000004, 0x00000000,
    0x00000003, 0x000200f8, 0x00000005, 0x00050041, 0x00000013, 0x00000014,
    0x00000010, 0x00000016, 0x0004003d, 0x00000007, 0x00000015, 0x00000014,
    0x0003003e, 0x00000009, 0x00000015, 0x000100fd, 0x00010038,
};

typedef struct TrianglePush {
    float clip_from_world[16];
    float corners[3][4];
    float color[4];
} TrianglePush;

static unsigned validation_messages = 0;

static VKAPI_ATTR VkBool32 VKAPI_CALL on_message(
    VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT types,
    const VkDebugUtilsMessengerCallbackDataEXT *data, void *user) {
    (void)severity;
    (void)types;
    (void)user;
    validation_messages++;
    fprintf(stderr, "validation: %s\n", data->pMessage);
    return VK_FALSE;
}

typedef struct Image {
    VkImage image;
    VkDeviceMemory memory;
    VkImageView view;
} Image;

static uint32_t memory_type(VkPhysicalDevice physical, uint32_t bits, VkMemoryPropertyFlags want) {
    VkPhysicalDeviceMemoryProperties props;
    vkGetPhysicalDeviceMemoryProperties(physical, &props);
    for (uint32_t i = 0; i < props.memoryTypeCount; i++) {
        if ((bits & (1u << i)) && (props.memoryTypes[i].propertyFlags & want) == want) {
            return i;
        }
    }
    fprintf(stderr, "no memory type with flags %#x\n", (unsigned)want);
    exit(1);
}

static Image make_image(VkPhysicalDevice physical, VkDevice device, VkFormat format,
                        VkImageUsageFlags usage, VkImageAspectFlags aspect, uint32_t w,
                        uint32_t h) {
    Image img;
    VkImageCreateInfo info = {
        .sType = VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO,
        .imageType = VK_IMAGE_TYPE_2D,
        .format = format,
        .extent = {w, h, 1},
        .mipLevels = 1,
        .arrayLayers = 1,
        .samples = VK_SAMPLE_COUNT_1_BIT,
        .tiling = VK_IMAGE_TILING_OPTIMAL,
        .usage = usage,
        .sharingMode = VK_SHARING_MODE_EXCLUSIVE,
        .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED,
    };
    CHECK_VK(vkCreateImage(device, &info, NULL, &img.image));
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(device, img.image, &req);
    VkMemoryAllocateInfo alloc = {
        .sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO,
        .allocationSize = req.size,
        .memoryTypeIndex =
            memory_type(physical, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT),
    };
    CHECK_VK(vkAllocateMemory(device, &alloc, NULL, &img.memory));
    CHECK_VK(vkBindImageMemory(device, img.image, img.memory, 0));
    VkImageViewCreateInfo view = {
        .sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO,
        .image = img.image,
        .viewType = VK_IMAGE_VIEW_TYPE_2D,
        .format = format,
        .subresourceRange = {aspect, 0, 1, 0, 1},
    };
    CHECK_VK(vkCreateImageView(device, &view, NULL, &img.view));
    return img;
}

static void destroy_image(VkDevice device, Image *img) {
    vkDestroyImageView(device, img->view, NULL);
    vkDestroyImage(device, img->image, NULL);
    vkFreeMemory(device, img->memory, NULL);
}

/* One image barrier (whole image, one aspect). */
static void barrier(VkCommandBuffer cmd, VkImage image, VkImageAspectFlags aspect,
                    VkPipelineStageFlags src_stage, VkAccessFlags src_access,
                    VkPipelineStageFlags dst_stage, VkAccessFlags dst_access,
                    VkImageLayout old_layout, VkImageLayout new_layout) {
    VkImageMemoryBarrier b = {
        .sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER,
        .srcAccessMask = src_access,
        .dstAccessMask = dst_access,
        .oldLayout = old_layout,
        .newLayout = new_layout,
        .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .image = image,
        .subresourceRange = {aspect, 0, 1, 0, 1},
    };
    vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 0, NULL, 0, NULL, 1, &b);
}

static int write_file(const char *path, const void *data, size_t bytes) {
    FILE *f = fopen(path, "wb");
    if (f == NULL || fwrite(data, 1, bytes, f) != bytes) {
        perror(path);
        if (f != NULL) {
            fclose(f);
        }
        return 1;
    }
    return fclose(f) != 0;
}

/* The composite as a PPM beside the raw file, for a look. */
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
    if (argc != 7) {
        fprintf(stderr, "usage: %s VOLUME WIDTH HEIGHT OUT.rgba OUT.depth OUT.limit\n", argv[0]);
        return 2;
    }
    const uint32_t w = (uint32_t)strtoul(argv[2], NULL, 10);
    const uint32_t h = (uint32_t)strtoul(argv[3], NULL, 10);
    const char *env = getenv("ISOCAST_VALIDATION");
    const int validation = env != NULL && strcmp(env, "1") == 0;

    /* The host's instance, with validation (synchronization included) when asked. */
    VkApplicationInfo app = {
        .sType = VK_STRUCTURE_TYPE_APPLICATION_INFO,
        .pApplicationName = "isocast C host",
        .apiVersion = VK_API_VERSION_1_2,
    };
    const char *layers[] = {"VK_LAYER_KHRONOS_validation"};
    const char *extensions[] = {VK_EXT_DEBUG_UTILS_EXTENSION_NAME};
    VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
    VkValidationFeaturesEXT features = {
        .sType = VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT,
        .enabledValidationFeatureCount = 1,
        .pEnabledValidationFeatures = enables,
    };
    VkDebugUtilsMessengerCreateInfoEXT messenger_info = {
        .sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT,
        .pNext = &features,
        .messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                           VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT,
        .messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT,
        .pfnUserCallback = on_message,
    };
    VkInstanceCreateInfo instance_info = {
        .sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO,
        .pNext = validation ? &messenger_info : NULL,
        .pApplicationInfo = &app,
        .enabledLayerCount = validation ? 1 : 0,
        .ppEnabledLayerNames = layers,
        .enabledExtensionCount = validation ? 1 : 0,
        .ppEnabledExtensionNames = extensions,
    };
    VkInstance instance;
    CHECK_VK(vkCreateInstance(&instance_info, NULL, &instance));
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    PFN_vkCreateDebugUtilsMessengerEXT create_messenger =
        (PFN_vkCreateDebugUtilsMessengerEXT)vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT");
    PFN_vkDestroyDebugUtilsMessengerEXT destroy_messenger =
        (PFN_vkDestroyDebugUtilsMessengerEXT)vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT");
    if (validation) {
        messenger_info.pNext = NULL;
        CHECK_VK(create_messenger(instance, &messenger_info, NULL, &messenger));
    }

    /* The first physical device, a queue family that draws and computes. */
    uint32_t count = 1;
    VkPhysicalDevice physical;
    VkResult listed = vkEnumeratePhysicalDevices(instance, &count, &physical);
    if ((listed != VK_SUCCESS && listed != VK_INCOMPLETE) || count == 0) {
        fprintf(stderr, "no Vulkan device\n");
        return 1;
    }
    VkQueueFamilyProperties families[16];
    uint32_t family_count = 16;
    vkGetPhysicalDeviceQueueFamilyProperties(physical, &family_count, families);
    uint32_t family = UINT32_MAX;
    for (uint32_t i = 0; i < family_count; i++) {
        VkQueueFlags want = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
        if ((families[i].queueFlags & want) == want) {
            family = i;
            break;
        }
    }
    if (family == UINT32_MAX) {
        fprintf(stderr, "no queue family draws and computes\n");
        return 1;
    }
    /* isocast's frame tickets are a timeline semaphore (core in Vulkan 1.2). */
    VkPhysicalDeviceVulkan12Features features12 = {
        .sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES,
        .timelineSemaphore = VK_TRUE,
    };
    float priority = 1.0f;
    VkDeviceQueueCreateInfo queue_info = {
        .sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO,
        .queueFamilyIndex = family,
        .queueCount = 1,
        .pQueuePriorities = &priority,
    };
    VkDeviceCreateInfo device_info = {
        .sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO,
        .pNext = &features12,
        .queueCreateInfoCount = 1,
        .pQueueCreateInfos = &queue_info,
    };
    VkDevice device;
    CHECK_VK(vkCreateDevice(physical, &device_info, NULL, &device));
    VkQueue queue;
    vkGetDeviceQueue(device, family, 0, &queue);

    /* isocast on the host's objects. */
    IsocastHostHandles handles = {
        .struct_size = sizeof handles,
        .instance = instance,
        .physical_device = physical,
        .device = device,
        .queue_family = family,
        .queue_index = 0,
        .buffer_device_address = 0,
    };
    IsocastContext *ctx = NULL;
    IsocastVolume *volume = NULL;
    IsocastRenderer *renderer = NULL;
    IsocastCompositor *compositor = NULL;
    CHECK_ISOCAST(isocast_context_from_raw(&handles, &ctx));
    CHECK_ISOCAST(isocast_volume_from_file(argv[1], &volume));
    CHECK_ISOCAST(isocast_renderer_create(ctx, &renderer));
    CHECK_ISOCAST(isocast_renderer_set_volume(renderer, volume));
    CHECK_ISOCAST(isocast_compositor_create(ctx, &compositor));
    IsocastSettings settings;
    CHECK_ISOCAST(isocast_settings_init(&settings));
    settings.width = w;
    settings.height = h;
    settings.iso = 128.0f;
    settings.method = ISOCAST_METHOD_PARKER;
    settings.bisections = 10;
    settings.normals = ISOCAST_NORMALS_CENTRAL4;
    IsocastCamera camera;
    CHECK_ISOCAST(isocast_camera_framing(volume, 35.0f, &camera));
    IsocastVolumeInfo info = {.struct_size = sizeof info};
    CHECK_ISOCAST(isocast_volume_info(volume, &info));
    IsocastHostProjection projection;
    CHECK_ISOCAST(isocast_host_projection_perspective(&camera, w, h, 0.1f, 1000.0f, &projection));

    /* The host's images: its colour and depth, the ray limit, isocast's colour and depth. */
    const VkImageUsageFlags copy = VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
    Image color = make_image(physical, device, VK_FORMAT_R8G8B8A8_UNORM,
                             VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | copy, VK_IMAGE_ASPECT_COLOR_BIT, w, h);
    Image depth = make_image(physical, device, VK_FORMAT_D32_SFLOAT,
                             VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT,
                             VK_IMAGE_ASPECT_DEPTH_BIT, w, h);
    Image limit = make_image(physical, device, VK_FORMAT_R32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT | copy,
                             VK_IMAGE_ASPECT_COLOR_BIT, w, h);
    Image iso_color = make_image(physical, device, VK_FORMAT_R8G8B8A8_UNORM,
                                 VK_IMAGE_USAGE_STORAGE_BIT | copy, VK_IMAGE_ASPECT_COLOR_BIT, w, h);
    Image iso_depth = make_image(physical, device, VK_FORMAT_R32_SFLOAT, VK_IMAGE_USAGE_STORAGE_BIT | copy,
                                 VK_IMAGE_ASPECT_COLOR_BIT, w, h);

    /* The readback buffer: host colour, isocast colour, isocast depth, ray limit. */
    const VkDeviceSize plane = (VkDeviceSize)w * h * 4;
    VkBufferCreateInfo buffer_info = {
        .sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO,
        .size = 4 * plane,
        .usage = VK_BUFFER_USAGE_TRANSFER_DST_BIT,
        .sharingMode = VK_SHARING_MODE_EXCLUSIVE,
    };
    VkBuffer readback;
    CHECK_VK(vkCreateBuffer(device, &buffer_info, NULL, &readback));
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(device, readback, &req);
    VkMemoryAllocateInfo alloc = {
        .sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO,
        .allocationSize = req.size,
        .memoryTypeIndex = memory_type(physical, req.memoryTypeBits,
                                       VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT),
    };
    VkDeviceMemory readback_memory;
    CHECK_VK(vkAllocateMemory(device, &alloc, NULL, &readback_memory));
    CHECK_VK(vkBindBufferMemory(device, readback, readback_memory, 0));

    /* The triangle's pass and pipeline. */
    VkAttachmentDescription attachments[2] = {
        {.format = VK_FORMAT_R8G8B8A8_UNORM, .samples = VK_SAMPLE_COUNT_1_BIT,
         .loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR, .storeOp = VK_ATTACHMENT_STORE_OP_STORE,
         .stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE, .stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
         .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED, .finalLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL},
        {.format = VK_FORMAT_D32_SFLOAT, .samples = VK_SAMPLE_COUNT_1_BIT,
         .loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR, .storeOp = VK_ATTACHMENT_STORE_OP_STORE,
         .stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE, .stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
         .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED, .finalLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL},
    };
    VkAttachmentReference color_ref = {0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkAttachmentReference depth_ref = {1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass = {
        .pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS,
        .colorAttachmentCount = 1,
        .pColorAttachments = &color_ref,
        .pDepthStencilAttachment = &depth_ref,
    };
    /* The attachments' writes before the final layouts' readers: the copy of the colour,
     * the compositor's sampling of the depth. */
    VkSubpassDependency after = {
        .srcSubpass = 0,
        .dstSubpass = VK_SUBPASS_EXTERNAL,
        .srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT,
        .dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
        .srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
        .dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_SHADER_READ_BIT,
    };
    VkRenderPassCreateInfo pass_info = {
        .sType = VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO,
        .attachmentCount = 2,
        .pAttachments = attachments,
        .subpassCount = 1,
        .pSubpasses = &subpass,
        .dependencyCount = 1,
        .pDependencies = &after,
    };
    VkRenderPass pass;
    CHECK_VK(vkCreateRenderPass(device, &pass_info, NULL, &pass));
    VkImageView views[2] = {color.view, depth.view};
    VkFramebufferCreateInfo fb_info = {
        .sType = VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO,
        .renderPass = pass,
        .attachmentCount = 2,
        .pAttachments = views,
        .width = w,
        .height = h,
        .layers = 1,
    };
    VkFramebuffer framebuffer;
    CHECK_VK(vkCreateFramebuffer(device, &fb_info, NULL, &framebuffer));
    VkPushConstantRange push_range = {VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                                      sizeof(TrianglePush)};
    VkPipelineLayoutCreateInfo layout_info = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO,
        .pushConstantRangeCount = 1,
        .pPushConstantRanges = &push_range,
    };
    VkPipelineLayout layout;
    CHECK_VK(vkCreatePipelineLayout(device, &layout_info, NULL, &layout));
    VkShaderModule modules[2];
    const uint32_t *codes[2] = {vertex_spirv, fragment_spirv};
    const size_t sizes[2] = {sizeof vertex_spirv, sizeof fragment_spirv};
    for (int i = 0; i < 2; i++) {
        VkShaderModuleCreateInfo module_info = {
            .sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO,
            .codeSize = sizes[i],
            .pCode = codes[i],
        };
        CHECK_VK(vkCreateShaderModule(device, &module_info, NULL, &modules[i]));
    }
    VkPipelineShaderStageCreateInfo stages[2] = {
        {.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, .stage = VK_SHADER_STAGE_VERTEX_BIT,
         .module = modules[0], .pName = "main"},
        {.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, .stage = VK_SHADER_STAGE_FRAGMENT_BIT,
         .module = modules[1], .pName = "main"},
    };
    VkPipelineVertexInputStateCreateInfo vertex_input = {.sType = VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
    VkPipelineInputAssemblyStateCreateInfo assembly = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO,
        .topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST,
    };
    VkViewport viewport = {0.0f, 0.0f, (float)w, (float)h, 0.0f, 1.0f};
    VkRect2D scissor = {{0, 0}, {w, h}};
    VkPipelineViewportStateCreateInfo viewport_state = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO,
        .viewportCount = 1,
        .pViewports = &viewport,
        .scissorCount = 1,
        .pScissors = &scissor,
    };
    VkPipelineRasterizationStateCreateInfo raster = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO,
        .polygonMode = VK_POLYGON_MODE_FILL,
        .cullMode = VK_CULL_MODE_NONE,
        .lineWidth = 1.0f,
    };
    VkPipelineMultisampleStateCreateInfo multisample = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO,
        .rasterizationSamples = VK_SAMPLE_COUNT_1_BIT,
    };
    VkPipelineDepthStencilStateCreateInfo depth_state = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO,
        .depthTestEnable = VK_TRUE,
        .depthWriteEnable = VK_TRUE,
        .depthCompareOp = VK_COMPARE_OP_LESS,
    };
    VkPipelineColorBlendAttachmentState blend_attachment = {.colorWriteMask = 0xf};
    VkPipelineColorBlendStateCreateInfo blend = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO,
        .attachmentCount = 1,
        .pAttachments = &blend_attachment,
    };
    VkGraphicsPipelineCreateInfo pipeline_info = {
        .sType = VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO,
        .stageCount = 2,
        .pStages = stages,
        .pVertexInputState = &vertex_input,
        .pInputAssemblyState = &assembly,
        .pViewportState = &viewport_state,
        .pRasterizationState = &raster,
        .pMultisampleState = &multisample,
        .pDepthStencilState = &depth_state,
        .pColorBlendState = &blend,
        .layout = layout,
        .renderPass = pass,
    };
    VkPipeline pipeline;
    CHECK_VK(vkCreateGraphicsPipelines(device, VK_NULL_HANDLE, 1, &pipeline_info, NULL, &pipeline));

    /* One frame. */
    VkCommandPoolCreateInfo pool_info = {
        .sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO,
        .queueFamilyIndex = family,
    };
    VkCommandPool pool;
    CHECK_VK(vkCreateCommandPool(device, &pool_info, NULL, &pool));
    VkCommandBufferAllocateInfo cmd_info = {
        .sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO,
        .commandPool = pool,
        .level = VK_COMMAND_BUFFER_LEVEL_PRIMARY,
        .commandBufferCount = 1,
    };
    VkCommandBuffer cmd;
    CHECK_VK(vkAllocateCommandBuffers(device, &cmd_info, &cmd));
    VkCommandBufferBeginInfo begin = {.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    CHECK_VK(vkBeginCommandBuffer(cmd, &begin));

    /* 1. The host's triangle, through the middle of the volume's box, tilted so that
     *    the surface is in front of it in places and behind it in others. */
    TrianglePush push;
    memcpy(push.clip_from_world, projection.clip_from_world, sizeof push.clip_from_world);
    float extent[3];
    for (int a = 0; a < 3; a++) {
        extent[a] = (float)(info.dims[a] - 1) * info.spacing[a];
    }
    const float corners[3][4] = {
        {-0.2f * extent[0], 0.5f * extent[1], -0.2f * extent[2], 1.0f},
        {1.2f * extent[0], 0.5f * extent[1], 0.3f * extent[2], 1.0f},
        {0.5f * extent[0], 0.5f * extent[1], 1.2f * extent[2], 1.0f},
    };
    memcpy(push.corners, corners, sizeof corners);
    const float triangle_color[4] = {0.1f, 0.8f, 0.3f, 1.0f};
    memcpy(push.color, triangle_color, sizeof push.color);
    VkClearValue clears[2] = {{.color = {{1.0f, 0.0f, 1.0f, 1.0f}}}, {.depthStencil = {1.0f, 0}}};
    VkRenderPassBeginInfo pass_begin = {
        .sType = VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO,
        .renderPass = pass,
        .framebuffer = framebuffer,
        .renderArea = {{0, 0}, {w, h}},
        .clearValueCount = 2,
        .pClearValues = clears,
    };
    vkCmdBeginRenderPass(cmd, &pass_begin, VK_SUBPASS_CONTENTS_INLINE);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline);
    vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof push, &push);
    vkCmdDraw(cmd, 3, 1, 0, 0);
    vkCmdEndRenderPass(cmd);

    /* 2. The host's depth → the rays' limit (the render pass's dependency made the depth
     *    writes visible to compute reads). */
    uint64_t ticket_value = 0;
    VkSemaphore ticket_semaphore = VK_NULL_HANDLE;
    CHECK_ISOCAST(isocast_begin_frame(renderer, &ticket_semaphore, &ticket_value));
    const VkImageAspectFlags colour = VK_IMAGE_ASPECT_COLOR_BIT;
    barrier(cmd, limit.image, colour, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
            VK_ACCESS_SHADER_WRITE_BIT, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL);
    CHECK_ISOCAST(isocast_compositor_record_ray_limit(compositor, renderer, cmd, depth.view, limit.view,
                                                      &camera, &projection));
    /* 3. isocast's ray cast, stopping at the triangle. */
    barrier(cmd, limit.image, colour, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
            VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT, VK_IMAGE_LAYOUT_GENERAL,
            VK_IMAGE_LAYOUT_GENERAL);
    barrier(cmd, iso_color.image, colour, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
            VK_ACCESS_SHADER_WRITE_BIT, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL);
    barrier(cmd, iso_depth.image, colour, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
            VK_ACCESS_SHADER_WRITE_BIT, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL);
    IsocastHostTarget target = {
        .struct_size = sizeof target,
        .color = iso_color.view,
        .depth = iso_depth.view,
        .premultiplied = VK_NULL_HANDLE,
        .width = w,
        .height = h,
    };
    CHECK_ISOCAST(isocast_record(renderer, cmd, &target, limit.view, &camera, &settings, 1));
    /* 4. Everything to the readback buffer. */
    VkImage compute_images[3] = {iso_color.image, iso_depth.image, limit.image};
    for (int i = 0; i < 3; i++) {
        barrier(cmd, compute_images[i], colour, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                VK_ACCESS_TRANSFER_READ_BIT, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
    }
    VkImage sources[4] = {color.image, iso_color.image, iso_depth.image, limit.image};
    for (int i = 0; i < 4; i++) {
        VkBufferImageCopy region = {
            .bufferOffset = (VkDeviceSize)i * plane,
            .imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1},
            .imageExtent = {w, h, 1},
        };
        vkCmdCopyImageToBuffer(cmd, sources[i], VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback, 1, &region);
    }
    VkBufferMemoryBarrier to_host = {
        .sType = VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER,
        .srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT,
        .dstAccessMask = VK_ACCESS_HOST_READ_BIT,
        .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .buffer = readback,
        .size = VK_WHOLE_SIZE,
    };
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 0, NULL, 1,
                         &to_host, 0, NULL);
    CHECK_VK(vkEndCommandBuffer(cmd));

    /* The submission signals the frame's ticket; the host waits on its own fence. */
    VkTimelineSemaphoreSubmitInfo timeline = {
        .sType = VK_STRUCTURE_TYPE_TIMELINE_SEMAPHORE_SUBMIT_INFO,
        .signalSemaphoreValueCount = 1,
        .pSignalSemaphoreValues = &ticket_value,
    };
    VkSubmitInfo submit = {
        .sType = VK_STRUCTURE_TYPE_SUBMIT_INFO,
        .pNext = &timeline,
        .commandBufferCount = 1,
        .pCommandBuffers = &cmd,
        .signalSemaphoreCount = 1,
        .pSignalSemaphores = &ticket_semaphore,
    };
    VkFenceCreateInfo fence_info = {.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VkFence fence;
    CHECK_VK(vkCreateFence(device, &fence_info, NULL, &fence));
    CHECK_VK(vkQueueSubmit(queue, 1, &submit, fence));
    CHECK_VK(vkWaitForFences(device, 1, &fence, VK_TRUE, 60ull * 1000 * 1000 * 1000));
    double gpu_ms = -1.0;
    CHECK_ISOCAST(isocast_recorded_gpu_time(renderer, 0, &gpu_ms));

    /* Composite by depth on the host: where isocast's ray stopped at the triangle
     * (depth +inf under a covered pixel), the triangle; everywhere else isocast. */
    void *mapped = NULL;
    CHECK_VK(vkMapMemory(device, readback_memory, 0, VK_WHOLE_SIZE, 0, &mapped));
    const uint8_t *host_rgba = mapped;
    const uint8_t *iso_rgba = host_rgba + plane;
    const float *iso_distance = (const float *)(host_rgba + 2 * plane);
    const float *ray_limit = (const float *)(host_rgba + 3 * plane);
    uint8_t *out = malloc(plane);
    size_t covered = 0, triangle_shown = 0;
    for (size_t i = 0; i < (size_t)w * h; i++) {
        int triangle = isfinite(ray_limit[i]);
        int show_triangle = triangle && !isfinite(iso_distance[i]);
        covered += (size_t)triangle;
        triangle_shown += (size_t)show_triangle;
        memcpy(out + 4 * i, (show_triangle ? host_rgba : iso_rgba) + 4 * i, 4);
    }
    int bad = write_file(argv[4], out, plane);
    bad |= write_ppm(argv[4], out, w, h);
    bad |= write_file(argv[5], iso_distance, plane);
    bad |= write_file(argv[6], ray_limit, plane);
    vkUnmapMemory(device, readback_memory);
    free(out);

    /* isocast's handles first (the renderer waits for its frames), then the host's. */
    isocast_compositor_destroy(compositor);
    isocast_renderer_destroy(renderer);
    isocast_volume_destroy(volume);
    isocast_context_destroy(ctx);
    vkDestroyFence(device, fence, NULL);
    vkDestroyCommandPool(device, pool, NULL);
    vkDestroyPipeline(device, pipeline, NULL);
    for (int i = 0; i < 2; i++) {
        vkDestroyShaderModule(device, modules[i], NULL);
    }
    vkDestroyPipelineLayout(device, layout, NULL);
    vkDestroyFramebuffer(device, framebuffer, NULL);
    vkDestroyRenderPass(device, pass, NULL);
    vkDestroyBuffer(device, readback, NULL);
    vkFreeMemory(device, readback_memory, NULL);
    Image *images[5] = {&color, &depth, &limit, &iso_color, &iso_depth};
    for (int i = 0; i < 5; i++) {
        destroy_image(device, images[i]);
    }
    vkDestroyDevice(device, NULL);
    if (messenger != VK_NULL_HANDLE) {
        destroy_messenger(instance, messenger, NULL);
    }
    vkDestroyInstance(instance, NULL);
    if (validation_messages != 0) {
        fprintf(stderr, "validation reported %u message(s)\n", validation_messages);
        return 1;
    }
    if (!bad) {
        printf("wrote %s: %ux%u, the triangle covers %zu pixels and is nearer in %zu; GPU %.2f ms%s\n",
               argv[4], w, h, covered, triangle_shown, gpu_ms, validation ? "; validation silent" : "");
    }
    return bad;
}
