// The floors `bumpmap`'s start-up is measured against (scripts/lavapipe-floor runs
// and times them): what any program pays on this Vulkan driver before and for its
// first frame, with nothing of bumpmap in it.
//
//   floor device                 create an instance and a device, destroy them
//   floor render VERT.spv FRAG.spv
//                                and render one 256x256 RGBA8 frame into a linear,
//                                host-visible image with a trivial pipeline (a
//                                triangle covering the viewport, one constant
//                                colour), wait for it and check its centre pixel
//
// Exit 0 when done (and the pixel right), nonzero with a message otherwise.
#include <vulkan/vulkan.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CK(x) do { VkResult r_ = (x); if (r_) { fprintf(stderr, "%s: VkResult %d\n", #x, r_); return 1; } } while (0)

// A SPIR-V file's words (malloc'd; *bytes set), or NULL with a message.
static uint32_t *read_spirv(const char *path, size_t *bytes) {
  FILE *f = fopen(path, "rb");
  if (!f) { perror(path); return NULL; }
  uint32_t *words = malloc(1 << 16);
  *bytes = fread(words, 1, 1 << 16, f);
  fclose(f);
  if (*bytes == 0 || *bytes % 4) { fprintf(stderr, "%s: not SPIR-V\n", path); return NULL; }
  return words;
}

int main(int argc, char **argv) {
  int render = argc == 4 && !strcmp(argv[1], "render");
  if (!render && !(argc == 2 && !strcmp(argv[1], "device"))) {
    fprintf(stderr, "usage: floor device | floor render VERT.spv FRAG.spv\n");
    return 2;
  }
  const uint32_t W = 256, H = 256;
  VkApplicationInfo ai = {VK_STRUCTURE_TYPE_APPLICATION_INFO, 0, "floor", 0, "floor", 0, VK_API_VERSION_1_3};
  VkInstanceCreateInfo ici = {VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO, 0, 0, &ai};
  VkInstance inst; CK(vkCreateInstance(&ici, 0, &inst));
  uint32_t n = 1; VkPhysicalDevice pd;
  vkEnumeratePhysicalDevices(inst, &n, &pd);
  if (!n) { fprintf(stderr, "no Vulkan device\n"); return 1; }
  float prio = 1; VkDeviceQueueCreateInfo q = {VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO, 0, 0, 0, 1, &prio};
  VkDeviceCreateInfo dci = {VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO, 0, 0, 1, &q};
  VkDevice d; CK(vkCreateDevice(pd, &dci, 0, &d));
  if (!render) {
    vkDestroyDevice(d, 0);
    vkDestroyInstance(inst, 0);
    return 0;
  }
  size_t vert_bytes, frag_bytes;
  uint32_t *vert = read_spirv(argv[2], &vert_bytes), *frag = read_spirv(argv[3], &frag_bytes);
  if (!vert || !frag) return 1;
  VkQueue queue; vkGetDeviceQueue(d, 0, 0, &queue);
  VkImageCreateInfo imci = {VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO, 0, 0, VK_IMAGE_TYPE_2D, VK_FORMAT_R8G8B8A8_UNORM,
    {W, H, 1}, 1, 1, VK_SAMPLE_COUNT_1_BIT, VK_IMAGE_TILING_LINEAR, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT,
    VK_SHARING_MODE_EXCLUSIVE, 0, 0, VK_IMAGE_LAYOUT_UNDEFINED};
  VkImage img; CK(vkCreateImage(d, &imci, 0, &img));
  VkMemoryRequirements mr; vkGetImageMemoryRequirements(d, img, &mr);
  VkPhysicalDeviceMemoryProperties mp; vkGetPhysicalDeviceMemoryProperties(pd, &mp);
  uint32_t type = 0;
  for (uint32_t i = 0; i < mp.memoryTypeCount; i++)
    if ((mr.memoryTypeBits & (1u << i)) && (mp.memoryTypes[i].propertyFlags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT)) { type = i; break; }
  VkMemoryAllocateInfo mai = {VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO, 0, mr.size, type};
  VkDeviceMemory mem; CK(vkAllocateMemory(d, &mai, 0, &mem)); CK(vkBindImageMemory(d, img, mem, 0));
  VkImageViewCreateInfo vci = {VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO, 0, 0, img, VK_IMAGE_VIEW_TYPE_2D,
    VK_FORMAT_R8G8B8A8_UNORM, {0}, {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1}};
  VkImageView view; CK(vkCreateImageView(d, &vci, 0, &view));
  VkAttachmentDescription att = {0, VK_FORMAT_R8G8B8A8_UNORM, VK_SAMPLE_COUNT_1_BIT, VK_ATTACHMENT_LOAD_OP_CLEAR,
    VK_ATTACHMENT_STORE_OP_STORE, VK_ATTACHMENT_LOAD_OP_DONT_CARE, VK_ATTACHMENT_STORE_OP_DONT_CARE,
    VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL};
  VkAttachmentReference ref = {0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
  VkSubpassDescription sub = {0, VK_PIPELINE_BIND_POINT_GRAPHICS, 0, 0, 1, &ref};
  VkRenderPassCreateInfo rpci = {VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO, 0, 0, 1, &att, 1, &sub};
  VkRenderPass rp; CK(vkCreateRenderPass(d, &rpci, 0, &rp));
  VkFramebufferCreateInfo fci = {VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO, 0, 0, rp, 1, &view, W, H, 1};
  VkFramebuffer fb; CK(vkCreateFramebuffer(d, &fci, 0, &fb));
  VkShaderModuleCreateInfo smv = {VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO, 0, 0, vert_bytes, vert};
  VkShaderModuleCreateInfo smf = {VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO, 0, 0, frag_bytes, frag};
  VkShaderModule vs, fs; CK(vkCreateShaderModule(d, &smv, 0, &vs)); CK(vkCreateShaderModule(d, &smf, 0, &fs));
  VkPipelineLayoutCreateInfo plci = {VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  VkPipelineLayout pl; CK(vkCreatePipelineLayout(d, &plci, 0, &pl));
  VkPipelineShaderStageCreateInfo st[2] = {
    {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, 0, 0, VK_SHADER_STAGE_VERTEX_BIT, vs, "main"},
    {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, 0, 0, VK_SHADER_STAGE_FRAGMENT_BIT, fs, "main"}};
  VkPipelineVertexInputStateCreateInfo vi = {VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  VkPipelineInputAssemblyStateCreateInfo ia = {VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO, 0, 0, VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST};
  VkViewport vp = {0, 0, W, H, 0, 1}; VkRect2D sc = {{0, 0}, {W, H}};
  VkPipelineViewportStateCreateInfo vps = {VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO, 0, 0, 1, &vp, 1, &sc};
  VkPipelineRasterizationStateCreateInfo rs = {VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  rs.polygonMode = VK_POLYGON_MODE_FILL; rs.cullMode = VK_CULL_MODE_NONE; rs.lineWidth = 1;
  VkPipelineMultisampleStateCreateInfo ms = {VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO, 0, 0, VK_SAMPLE_COUNT_1_BIT};
  VkPipelineColorBlendAttachmentState cba = {0}; cba.colorWriteMask = 0xf;
  VkPipelineColorBlendStateCreateInfo cb = {VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO, 0, 0, 0, 0, 1, &cba};
  VkGraphicsPipelineCreateInfo gp = {VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO, 0, 0, 2, st, &vi, &ia, 0, &vps, &rs, &ms, 0, &cb, 0, pl, rp, 0};
  VkPipeline pipe; CK(vkCreateGraphicsPipelines(d, 0, 1, &gp, 0, &pipe));
  VkCommandPoolCreateInfo cpci = {VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO, 0, 0, 0};
  VkCommandPool pool; CK(vkCreateCommandPool(d, &cpci, 0, &pool));
  VkCommandBufferAllocateInfo cbai = {VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO, 0, pool, VK_COMMAND_BUFFER_LEVEL_PRIMARY, 1};
  VkCommandBuffer cmd; CK(vkAllocateCommandBuffers(d, &cbai, &cmd));
  VkCommandBufferBeginInfo bi = {VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO, 0, VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT};
  CK(vkBeginCommandBuffer(cmd, &bi));
  VkClearValue clear = {{{0, 0, 0, 0}}};
  VkRenderPassBeginInfo rpbi = {VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO, 0, rp, fb, {{0, 0}, {W, H}}, 1, &clear};
  vkCmdBeginRenderPass(cmd, &rpbi, VK_SUBPASS_CONTENTS_INLINE);
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipe);
  vkCmdDraw(cmd, 3, 1, 0, 0);
  vkCmdEndRenderPass(cmd);
  CK(vkEndCommandBuffer(cmd));
  VkFenceCreateInfo fci2 = {VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  VkFence fence; CK(vkCreateFence(d, &fci2, 0, &fence));
  VkSubmitInfo si = {VK_STRUCTURE_TYPE_SUBMIT_INFO, 0, 0, 0, 0, 1, &cmd};
  CK(vkQueueSubmit(queue, 1, &si, fence)); CK(vkWaitForFences(d, 1, &fence, 1, ~0ull));
  unsigned char *p; CK(vkMapMemory(d, mem, 0, VK_WHOLE_SIZE, 0, (void **)&p));
  VkImageSubresource isr = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0}; VkSubresourceLayout lay; vkGetImageSubresourceLayout(d, img, &isr, &lay);
  unsigned char px[4]; memcpy(px, p + lay.offset + (H / 2) * lay.rowPitch + (W / 2) * 4, 4);
  vkUnmapMemory(d, mem);
  if (px[0] != 51 || px[1] != 128 || px[2] != 230 || px[3] != 255) { fprintf(stderr, "centre pixel %d %d %d %d, not 51 128 230 255\n", px[0], px[1], px[2], px[3]); return 3; }
  vkDestroyFence(d, fence, 0); vkDestroyCommandPool(d, pool, 0); vkDestroyPipeline(d, pipe, 0);
  vkDestroyPipelineLayout(d, pl, 0); vkDestroyShaderModule(d, vs, 0); vkDestroyShaderModule(d, fs, 0);
  vkDestroyFramebuffer(d, fb, 0); vkDestroyRenderPass(d, rp, 0); vkDestroyImageView(d, view, 0);
  vkDestroyImage(d, img, 0); vkFreeMemory(d, mem, 0); vkDestroyDevice(d, 0); vkDestroyInstance(inst, 0);
  free(vert); free(frag);
  return 0;
}
