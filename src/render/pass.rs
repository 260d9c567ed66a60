//! What every view pass records (the main camera and each cube face): clear,
//! the sky behind everything, then the planned draws. Barriers live in the
//! render passes' subpass dependencies (src/vk/pipeline.rs).

use super::gpu::DrawCall;
use super::resources::SceneResources;
use crate::error::Result;
use crate::scene::Vertex;
use crate::vk::pipeline::{GraphicsDesc, Pipeline, PipelineLayout, RenderPass, ShaderModule};
use crate::vk::Device;
use ash::vk;
use std::sync::Arc;

/// Push constants of every draw, as glsl/include/bindings.glsl declares them.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PushConstants {
    pub pass_index: u32,
    pub draw_index: u32,
}
pub const PUSH_CONSTANT_BYTES: u32 = size_of::<PushConstants>() as u32;

/// The sky and mesh pipelines for one kind of target.
pub struct ViewPipelines {
    pub sky: Pipeline,
    pub mesh: Pipeline,
}

/// The fragment shaders every view pipeline shares.
pub struct Fragments {
    pub mesh: ShaderModule,
    pub sky: ShaderModule,
}

impl Fragments {
    /// `trace`: mirrors trace their rays (the main pass of lookup "trace").
    pub fn new(device: &Arc<Device>, trace: bool) -> Result<Fragments> {
        let mesh = match (trace, device.info.dynamic_indexing) {
            (false, true) => "mesh.frag",
            (false, false) => "mesh_static.frag",
            (true, true) => "mesh_trace.frag",
            (true, false) => "mesh_trace_static.frag",
        };
        Ok(Fragments {
            mesh: ShaderModule::new(device, mesh)?,
            sky: ShaderModule::new(device, "sky.frag")?,
        })
    }
}

/// Which vertex shaders a kind of view uses: `"mesh"` + `variant` + `".vert"`.
pub fn vertex_variant(variant: &str) -> (String, String) {
    (format!("mesh{variant}.vert"), format!("sky{variant}.vert"))
}

impl ViewPipelines {
    /// `front_face` follows the target's orientation: the main pass flips Y with a
    /// negative viewport height (counter-clockwise stays front), the cube faces do
    /// not flip (their images are mirrored, so clockwise is front). `variant`
    /// picks the vertex shaders ("", "_multiview", "_layered").
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        variant: &str,
        fragments: &Fragments,
        layout: &PipelineLayout,
        pass: &RenderPass,
        front_face: vk::FrontFace,
    ) -> Result<ViewPipelines> {
        let (mesh_vert, sky_vert) = vertex_variant(variant);
        let mesh_vert = ShaderModule::new(device, &mesh_vert)?;
        let sky_vert = ShaderModule::new(device, &sky_vert)?;
        let sky = Pipeline::graphics(
            device,
            &GraphicsDesc {
                name: &format!("{name} sky"),
                vertex: &sky_vert,
                fragment: &fragments.sky,
                vertex_stride: 0,
                attributes: &[],
                depth_test: false,
                cull: vk::CullModeFlags::NONE,
                front_face,
            },
            layout,
            pass,
        )?;
        let mesh = Pipeline::graphics(
            device,
            &GraphicsDesc {
                name: &format!("{name} meshes"),
                vertex: &mesh_vert,
                fragment: &fragments.mesh,
                vertex_stride: size_of::<Vertex>() as u32,
                attributes: &[
                    (0, vk::Format::R32G32B32_SFLOAT, 0),
                    (1, vk::Format::R32G32B32_SFLOAT, 12),
                    (2, vk::Format::R32G32_SFLOAT, 24),
                ],
                depth_test: true,
                cull: vk::CullModeFlags::BACK,
                front_face,
            },
            layout,
            pass,
        )?;
        Ok(ViewPipelines { sky, mesh })
    }
}

/// One view to record into.
pub struct ViewTarget {
    pub name: String,
    pub render_pass: vk::RenderPass,
    pub framebuffer: vk::Framebuffer,
    pub extent: vk::Extent2D,
    /// Negative viewport height: image rows run top to bottom like a photograph.
    pub flip_y: bool,
}

pub struct ViewInputs<'a> {
    pub pipelines: &'a ViewPipelines,
    pub layout: &'a PipelineLayout,
    pub set: vk::DescriptorSet,
    pub resources: &'a SceneResources,
}

/// Records one render pass: the sky, then every call, each drawn `instances`
/// times (6 for layered rendering, whose vertex shader picks the layer).
pub fn record_view(
    device: &Device,
    cmd: vk::CommandBuffer,
    target: &ViewTarget,
    inputs: &ViewInputs<'_>,
    pass_index: u32,
    calls: &[DrawCall],
    instances: u32,
) {
    let raw = &device.raw;
    device.begin_label(cmd, &target.name);
    let clear = [
        vk::ClearValue {
            color: vk::ClearColorValue {
                float32: [0.0, 0.0, 0.0, 1.0],
            },
        },
        // Reversed Z: 0 is the far plane.
        vk::ClearValue {
            depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 },
        },
    ];
    let area = vk::Rect2D {
        offset: vk::Offset2D::default(),
        extent: target.extent,
    };
    let begin = vk::RenderPassBeginInfo::default()
        .render_pass(target.render_pass)
        .framebuffer(target.framebuffer)
        .render_area(area)
        .clear_values(&clear);
    let (w, h) = (target.extent.width as f32, target.extent.height as f32);
    let viewport = if target.flip_y {
        vk::Viewport {
            x: 0.0,
            y: h,
            width: w,
            height: -h,
            min_depth: 0.0,
            max_depth: 1.0,
        }
    } else {
        vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: w,
            height: h,
            min_depth: 0.0,
            max_depth: 1.0,
        }
    };
    let push = |draw_index: u32| {
        let pc = PushConstants { pass_index, draw_index };
        unsafe {
            raw.cmd_push_constants(
                cmd,
                inputs.layout.raw,
                vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::bytes_of(&pc),
            )
        };
    };
    unsafe {
        raw.cmd_begin_render_pass(cmd, &begin, vk::SubpassContents::INLINE);
        raw.cmd_set_viewport(cmd, 0, &[viewport]);
        raw.cmd_set_scissor(cmd, 0, &[area]);
        raw.cmd_bind_descriptor_sets(
            cmd,
            vk::PipelineBindPoint::GRAPHICS,
            inputs.layout.raw,
            0,
            &[inputs.set],
            &[],
        );
        raw.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, inputs.pipelines.sky.raw);
        push(0);
        raw.cmd_draw(cmd, 3, instances, 0, 0);
        raw.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, inputs.pipelines.mesh.raw);
        raw.cmd_bind_vertex_buffers(cmd, 0, &[inputs.resources.vertices.raw], &[0]);
        raw.cmd_bind_index_buffer(cmd, inputs.resources.indices.raw, 0, vk::IndexType::UINT32);
        for call in calls {
            let m = inputs.resources.meshes[call.mesh];
            push(call.draw_index);
            raw.cmd_draw_indexed(cmd, m.index_count, instances, m.first_index, m.vertex_offset, 0);
        }
        raw.cmd_end_render_pass(cmd);
    }
    device.end_label(cmd);
}
