//! Shader modules, render passes, framebuffers, pipeline layouts and
//! pipelines, each retired to the deletion queue on drop.

use super::census::HandleKind;
use super::deletion::Retired;
use super::descriptor::DescriptorSetLayout;
use super::Device;
use crate::error::Result;
use ash::vk;
use std::ffi::CStr;
use std::sync::Arc;

/// SPIR-V compiled by build.rs, by source file name ("mesh.vert").
pub fn spirv(name: &str) -> &'static [u8] {
    macro_rules! shaders {
        ($($file:literal),* $(,)?) => {
            match name {
                $($file => include_bytes!(concat!(env!("OUT_DIR"), "/", $file, ".spv")),)*
                // Invariant: every caller names a shader in glsl/ listed here.
                _ => panic!("no shader named {name}"),
            }
        };
    }
    shaders!(
        "mesh.vert",
        "mesh_multiview.vert",
        "mesh_layered.vert",
        "mesh.frag",
        "mesh_static.frag",
        "mesh_trace.frag",
        "mesh_trace_static.frag",
        "mesh_hybrid.frag",
        "mesh_hybrid_static.frag",
        "mesh_self.frag",
        "mesh_self_static.frag",
        "mesh_trace_self.frag",
        "mesh_trace_self_static.frag",
        "mesh_hybrid_self.frag",
        "mesh_hybrid_self_static.frag",
        "sky.vert",
        "sky_multiview.vert",
        "sky_layered.vert",
        "sky.frag",
        "reference.comp",
        "reference_static.comp",
        "reference_rq.comp",
        "reference.rgen",
        "reference.rchit",
        "reference.rmiss",
        "probe_distance.comp",
        "distance_pyramid.comp",
        "probe_filter.comp",
        "trace_rays.comp",
        "trace_rays_static.comp",
        "march_rays.comp",
        "march_rays_static.comp",
        "march_rays_self.comp",
        "march_rays_self_static.comp",
        "present.vert",
        "present.frag",
    )
}

pub struct ShaderModule {
    pub raw: vk::ShaderModule,
    device: Arc<Device>,
}

impl ShaderModule {
    pub fn new(device: &Arc<Device>, name: &str) -> Result<ShaderModule> {
        let bytes = spirv(name);
        let words: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        // SAFETY: build.rs wrote valid SPIR-V; the words outlive the call.
        let raw = unsafe {
            device
                .raw
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)
        }?;
        device.census.created(HandleKind::ShaderModule, 1);
        device.set_name(raw, name);
        Ok(ShaderModule {
            raw,
            device: device.clone(),
        })
    }
}

impl Drop for ShaderModule {
    fn drop(&mut self) {
        self.device.retire(Retired::ShaderModule(self.raw));
    }
}

pub struct RenderPass {
    pub raw: vk::RenderPass,
    device: Arc<Device>,
}

impl RenderPass {
    /// One subpass: a cleared colour attachment left in `color_final` and a
    /// cleared depth attachment, stored when `keep_depth` (a later pass reads
    /// it), else its contents are not kept. `view_mask` non-zero makes it a
    /// multiview pass broadcasting to those layers.
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        (color, depth): (vk::Format, vk::Format),
        (color_final, keep_depth): (vk::ImageLayout, bool),
        view_mask: u32,
    ) -> Result<RenderPass> {
        Self::with_color_load(device, name, (color, depth), (color_final, keep_depth), view_mask, None)
    }

    /// As `new`, but the colour attachment keeps what it holds (`kept_in`: its
    /// layout before the pass): a layered pass over some of a cube's faces
    /// must not clear the others. Compatible with `new`'s pass of the same
    /// formats, so the same pipelines and framebuffers serve both.
    pub fn keeping_color(
        device: &Arc<Device>,
        name: &str,
        (color, depth): (vk::Format, vk::Format),
        (kept_in, keep_depth): (vk::ImageLayout, bool),
    ) -> Result<RenderPass> {
        Self::with_color_load(device, name, (color, depth), (kept_in, keep_depth), 0, Some(kept_in))
    }

    /// One subpass drawing every pixel of a swapchain image (nothing loaded),
    /// left in PRESENT_SRC_KHR; no depth.
    pub fn present(device: &Arc<Device>, name: &str, format: vk::Format) -> Result<RenderPass> {
        let attachments = [vk::AttachmentDescription::default()
            .format(format)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(vk::AttachmentLoadOp::DONT_CARE)
            .store_op(vk::AttachmentStoreOp::STORE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(vk::ImageLayout::PRESENT_SRC_KHR)];
        let color_ref = [vk::AttachmentReference::default()
            .attachment(0)
            .layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)];
        let subpass = [vk::SubpassDescription::default()
            .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
            .color_attachments(&color_ref)];
        // The image is acquired by a semaphore the submission waits on at
        // COLOR_ATTACHMENT_OUTPUT: the layout change and the writes come after
        // that wait. The present's semaphore orders what follows; a
        // screenshot's copy (Swapchain::record_readback) follows the second
        // dependency, which makes the writes visible to transfers (a barrier
        // out of PRESENT_SRC_KHR should name no access of its own).
        let dependencies = [
            vk::SubpassDependency::default()
                .src_subpass(vk::SUBPASS_EXTERNAL)
                .dst_subpass(0)
                .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                .src_access_mask(vk::AccessFlags::empty())
                .dst_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                .dst_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE),
            vk::SubpassDependency::default()
                .src_subpass(0)
                .dst_subpass(vk::SUBPASS_EXTERNAL)
                .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags::TRANSFER)
                .dst_access_mask(vk::AccessFlags::TRANSFER_READ),
        ];
        let info = vk::RenderPassCreateInfo::default()
            .attachments(&attachments)
            .subpasses(&subpass)
            .dependencies(&dependencies);
        // SAFETY: every array the create info points to outlives the call.
        let raw = unsafe { device.raw.create_render_pass(&info, None) }?;
        device.census.created(HandleKind::RenderPass, 1);
        device.set_name(raw, name);
        Ok(RenderPass {
            raw,
            device: device.clone(),
        })
    }

    fn with_color_load(
        device: &Arc<Device>,
        name: &str,
        (color, depth): (vk::Format, vk::Format),
        (color_final, keep_depth): (vk::ImageLayout, bool),
        view_mask: u32,
        kept_in: Option<vk::ImageLayout>,
    ) -> Result<RenderPass> {
        let attachments = [
            vk::AttachmentDescription::default()
                .format(color)
                .samples(vk::SampleCountFlags::TYPE_1)
                .load_op(if kept_in.is_some() {
                    vk::AttachmentLoadOp::LOAD
                } else {
                    vk::AttachmentLoadOp::CLEAR
                })
                .store_op(vk::AttachmentStoreOp::STORE)
                .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
                .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
                .initial_layout(kept_in.unwrap_or(vk::ImageLayout::UNDEFINED))
                .final_layout(color_final),
            vk::AttachmentDescription::default()
                .format(depth)
                .samples(vk::SampleCountFlags::TYPE_1)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .store_op(if keep_depth {
                    vk::AttachmentStoreOp::STORE
                } else {
                    vk::AttachmentStoreOp::DONT_CARE
                })
                .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
                .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
                .initial_layout(vk::ImageLayout::UNDEFINED)
                .final_layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL),
        ];
        let color_ref = [vk::AttachmentReference::default()
            .attachment(0)
            .layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)];
        let depth_ref = vk::AttachmentReference::default()
            .attachment(1)
            .layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL);
        let subpass = [vk::SubpassDescription::default()
            .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
            .color_attachments(&color_ref)
            .depth_stencil_attachment(&depth_ref)];
        let fragment_tests = vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS;
        let dependencies = [
            // Before: the previous pass that used the same depth image (the six faces
            // of a probe share one) must finish its depth writes, and earlier reads
            // of this colour image (a probe sampled by the last frame's passes, or
            // the previous frame's read-back copy still in flight) must finish
            // before it is cleared.
            vk::SubpassDependency::default()
                .src_subpass(vk::SUBPASS_EXTERNAL)
                .dst_subpass(0)
                .src_stage_mask(
                    fragment_tests
                        | vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT
                        | vk::PipelineStageFlags::FRAGMENT_SHADER
                        | vk::PipelineStageFlags::TRANSFER,
                )
                .src_access_mask(
                    vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE | vk::AccessFlags::COLOR_ATTACHMENT_WRITE,
                )
                .dst_stage_mask(fragment_tests | vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                .dst_access_mask(
                    vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ
                        | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE
                        | vk::AccessFlags::COLOR_ATTACHMENT_READ
                        | vk::AccessFlags::COLOR_ATTACHMENT_WRITE,
                ),
            // After: colour writes are visible to the fragment shaders that sample
            // the probe and to the copy that reads the final image back.
            vk::SubpassDependency::default()
                .src_subpass(0)
                .dst_subpass(vk::SUBPASS_EXTERNAL)
                .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
                .dst_stage_mask(vk::PipelineStageFlags::FRAGMENT_SHADER | vk::PipelineStageFlags::TRANSFER)
                .dst_access_mask(vk::AccessFlags::SHADER_READ | vk::AccessFlags::TRANSFER_READ),
        ];
        let masks = [view_mask];
        // All views are rendered together and see the same geometry.
        let mut multiview = vk::RenderPassMultiviewCreateInfo::default()
            .view_masks(&masks)
            .correlation_masks(&masks);
        let mut info = vk::RenderPassCreateInfo::default()
            .attachments(&attachments)
            .subpasses(&subpass)
            .dependencies(&dependencies);
        if view_mask != 0 {
            info = info.push_next(&mut multiview);
        }
        // SAFETY: every array the create info points to outlives the call.
        let raw = unsafe { device.raw.create_render_pass(&info, None) }?;
        device.census.created(HandleKind::RenderPass, 1);
        device.set_name(raw, name);
        Ok(RenderPass {
            raw,
            device: device.clone(),
        })
    }
}

impl Drop for RenderPass {
    fn drop(&mut self) {
        self.device.retire(Retired::RenderPass(self.raw));
    }
}

pub struct Framebuffer {
    pub raw: vk::Framebuffer,
    pub extent: vk::Extent2D,
    device: Arc<Device>,
}

impl Framebuffer {
    /// `layers` is 1 except for layered rendering (a multiview pass takes its
    /// layers from the view mask and needs 1 here).
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        pass: &RenderPass,
        views: &[vk::ImageView],
        extent: vk::Extent2D,
        layers: u32,
    ) -> Result<Framebuffer> {
        let info = vk::FramebufferCreateInfo::default()
            .render_pass(pass.raw)
            .attachments(views)
            .width(extent.width)
            .height(extent.height)
            .layers(layers);
        // SAFETY: the pass and views are alive and match in count and format.
        let raw = unsafe { device.raw.create_framebuffer(&info, None) }?;
        device.census.created(HandleKind::Framebuffer, 1);
        device.set_name(raw, name);
        Ok(Framebuffer {
            raw,
            extent,
            device: device.clone(),
        })
    }
}

impl Drop for Framebuffer {
    fn drop(&mut self) {
        self.device.retire(Retired::Framebuffer(self.raw));
    }
}

pub struct PipelineLayout {
    pub raw: vk::PipelineLayout,
    device: Arc<Device>,
}

impl PipelineLayout {
    /// Set `i` is `sets[i]`; `push_constant_bytes` 0: no push constants,
    /// else one range at offset 0 for the vertex and fragment stages.
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        sets: &[&DescriptorSetLayout],
        push_constant_bytes: u32,
    ) -> Result<PipelineLayout> {
        let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        Self::with_push_stages(device, name, sets, push_constant_bytes, stages)
    }

    /// As `new`, with the push constants for `stages`.
    pub fn with_push_stages(
        device: &Arc<Device>,
        name: &str,
        sets: &[&DescriptorSetLayout],
        push_constant_bytes: u32,
        stages: vk::ShaderStageFlags,
    ) -> Result<PipelineLayout> {
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(stages)
            .offset(0)
            .size(push_constant_bytes)];
        let layouts: Vec<vk::DescriptorSetLayout> = sets.iter().map(|s| s.raw).collect();
        let ranges = if push_constant_bytes == 0 {
            &ranges[..0]
        } else {
            &ranges[..]
        };
        let info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(&layouts)
            .push_constant_ranges(ranges);
        // SAFETY: the set layouts are alive for the call (a pipeline layout does
        // not need them afterwards).
        let raw = unsafe { device.raw.create_pipeline_layout(&info, None) }?;
        device.census.created(HandleKind::PipelineLayout, 1);
        device.set_name(raw, name);
        Ok(PipelineLayout {
            raw,
            device: device.clone(),
        })
    }
}

impl Drop for PipelineLayout {
    fn drop(&mut self) {
        self.device.retire(Retired::PipelineLayout(self.raw));
    }
}

/// What differs between the graphics pipelines cubeflect makes.
pub struct GraphicsDesc<'a> {
    pub name: &'a str,
    pub vertex: &'a ShaderModule,
    pub fragment: &'a ShaderModule,
    /// Vertex stride and (location, format, offset) attributes; empty for a
    /// full-screen pass that makes its vertices from gl_VertexIndex.
    pub vertex_stride: u32,
    pub attributes: &'a [(u32, vk::Format, u32)],
    pub depth_test: bool,
    pub cull: vk::CullModeFlags,
    pub front_face: vk::FrontFace,
}

pub struct Pipeline {
    pub raw: vk::Pipeline,
    device: Arc<Device>,
}

impl Pipeline {
    /// Takes ownership of a pipeline made elsewhere in `vk` (the ray-tracing one).
    pub(super) fn from_raw(device: &Arc<Device>, raw: vk::Pipeline, name: &str) -> Pipeline {
        device.census.created(HandleKind::Pipeline, 1);
        device.set_name(raw, name);
        Pipeline {
            raw,
            device: device.clone(),
        }
    }
}

pub(super) const ENTRY: &CStr = c"main";

impl Pipeline {
    pub fn graphics(
        device: &Arc<Device>,
        desc: &GraphicsDesc<'_>,
        layout: &PipelineLayout,
        pass: &RenderPass,
    ) -> Result<Pipeline> {
        let stages = [
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(desc.vertex.raw)
                .name(ENTRY),
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(desc.fragment.raw)
                .name(ENTRY),
        ];
        let bindings = [vk::VertexInputBindingDescription::default()
            .binding(0)
            .stride(desc.vertex_stride)
            .input_rate(vk::VertexInputRate::VERTEX)];
        let attributes: Vec<_> = desc
            .attributes
            .iter()
            .map(|&(location, format, offset)| {
                vk::VertexInputAttributeDescription::default()
                    .location(location)
                    .binding(0)
                    .format(format)
                    .offset(offset)
            })
            .collect();
        let vertex_input = if desc.attributes.is_empty() {
            vk::PipelineVertexInputStateCreateInfo::default()
        } else {
            vk::PipelineVertexInputStateCreateInfo::default()
                .vertex_binding_descriptions(&bindings)
                .vertex_attribute_descriptions(&attributes)
        };
        let assembly =
            vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(desc.cull)
            .front_face(desc.front_face)
            .line_width(1.0);
        let multisample =
            vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
        // Reversed Z: depth is cleared to 0 and nearer fragments have larger depth.
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(desc.depth_test)
            .depth_write_enable(desc.depth_test)
            .depth_compare_op(vk::CompareOp::GREATER);
        let blend_attachments =
            [vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA)];
        let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
        let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let info = vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(layout.raw)
            .render_pass(pass.raw)
            .subpass(0);
        // SAFETY: every state the create info points to outlives the call.
        let raw = unsafe {
            device
                .raw
                .create_graphics_pipelines(vk::PipelineCache::null(), &[info], None)
        }
        .map_err(|(_, e)| e)?[0];
        device.census.created(HandleKind::Pipeline, 1);
        device.set_name(raw, desc.name);
        Ok(Pipeline {
            raw,
            device: device.clone(),
        })
    }
}

impl Pipeline {
    pub fn compute(
        device: &Arc<Device>,
        name: &str,
        module: &ShaderModule,
        layout: &PipelineLayout,
    ) -> Result<Pipeline> {
        let stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module.raw)
            .name(ENTRY);
        let info = vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout.raw);
        // SAFETY: as for graphics pipelines.
        let raw = unsafe {
            device
                .raw
                .create_compute_pipelines(vk::PipelineCache::null(), &[info], None)
        }
        .map_err(|(_, e)| e)?[0];
        device.census.created(HandleKind::Pipeline, 1);
        device.set_name(raw, name);
        Ok(Pipeline {
            raw,
            device: device.clone(),
        })
    }
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        self.device.retire(Retired::Pipeline(self.raw));
    }
}
