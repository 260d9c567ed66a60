//! What every view pass records (the main camera and each cube face): clear,
//! the sky behind everything, then the planned draws. Barriers live in the
//! render passes' subpass dependencies (src/vk/pipeline.rs).

use crate::error::Result;
use crate::gpu_scene::mesh::{vertex_attributes, GpuMeshes, VERTEX_STRIDE};
use crate::render::frame::data::DrawCall;
use crate::vk::pipeline::{Framebuffer, GraphicsDesc, Pipeline, PipelineLayout, RenderPass, ShaderModule};
use crate::vk::{Cmd, Device};
use ash::vk;
use std::ops::Range;
use std::sync::Arc;

/// Push constants of every draw, as glsl/include/raster.glsl declares them.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PushConstants {
    pub view_index: u32,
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

/// How the main pass's mirrors shade what their probes cannot answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MirrorRays {
    /// They trace nothing (the probe passes; lookups without tracing).
    None,
    /// They trace their rays in the fragment shader (lookup "trace", and
    /// "hybrid" with `--trace-in-place`, which marches there too).
    InPlace,
    /// They append them to the march list for the march pass, which lists
    /// what the probes cannot answer for the trace pass (lookup "hybrid").
    Deferred,
}

impl Fragments {
    /// `self_trace`: the variant whose mirrors trace their own mesh first
    /// (glsl/include/self_trace.glsl), for a scene that has such a mirror.
    pub fn new(device: &Arc<Device>, rays: MirrorRays, self_trace: bool) -> Result<Fragments> {
        let stem = match rays {
            MirrorRays::None => "mesh",
            MirrorRays::InPlace => "mesh_trace",
            MirrorRays::Deferred => "mesh_hybrid",
        };
        let own = if self_trace { "_self" } else { "" };
        let suffix = if device.info.dynamic_indexing { "" } else { "_static" };
        Ok(Fragments {
            mesh: ShaderModule::new(device, &format!("{stem}{own}{suffix}.frag"))?,
            sky: ShaderModule::new(device, "sky.frag")?,
        })
    }
}

/// What differs between the main view's pipelines and a probe strategy's.
pub struct ViewKind<'a> {
    pub name: &'a str,
    /// Picks the vertex shaders: `"mesh"` + variant + `".vert"` ("", "_multiview", "_layered").
    pub variant: &'a str,
    /// The main pass flips Y with a negative viewport height (counter-clockwise
    /// stays front); the cube faces do not flip (their images are mirrored, so
    /// clockwise is front).
    pub front_face: vk::FrontFace,
}

impl ViewPipelines {
    pub fn new(
        device: &Arc<Device>,
        kind: &ViewKind<'_>,
        fragments: &Fragments,
        layout: &PipelineLayout,
        pass: &RenderPass,
    ) -> Result<ViewPipelines> {
        let mesh_vert = ShaderModule::new(device, &format!("mesh{}.vert", kind.variant))?;
        let sky_vert = ShaderModule::new(device, &format!("sky{}.vert", kind.variant))?;
        let sky = Pipeline::graphics(
            device,
            &GraphicsDesc {
                name: &format!("{} sky", kind.name),
                vertex: &sky_vert,
                fragment: &fragments.sky,
                vertex_stride: 0,
                attributes: &[],
                depth_test: false,
                cull: vk::CullModeFlags::NONE,
                front_face: kind.front_face,
            },
            layout,
            pass,
        )?;
        let mesh = Pipeline::graphics(
            device,
            &GraphicsDesc {
                name: &format!("{} meshes", kind.name),
                vertex: &mesh_vert,
                fragment: &fragments.mesh,
                vertex_stride: VERTEX_STRIDE,
                attributes: &vertex_attributes(),
                depth_test: true,
                cull: vk::CullModeFlags::BACK,
                front_face: kind.front_face,
            },
            layout,
            pass,
        )?;
        Ok(ViewPipelines { sky, mesh })
    }
}

/// One view to record into.
pub struct ViewTarget<'a> {
    pub name: &'a str,
    pub render_pass: &'a RenderPass,
    pub framebuffer: &'a Framebuffer,
    /// Negative viewport height: image rows run top to bottom like a photograph.
    pub flip_y: bool,
    /// Render only this rectangle (None: the whole framebuffer).
    pub area: Option<vk::Rect2D>,
}

/// What a view pass draws with: pipelines, the layout, set 0 (the scene) and
/// set 1 (draws and probes, as the round before left them), and the meshes.
pub struct ViewInputs<'a> {
    pub pipelines: &'a ViewPipelines,
    pub layout: &'a PipelineLayout,
    pub sets: [vk::DescriptorSet; 2],
    pub meshes: &'a GpuMeshes,
}

/// The sky of a view that is one image (not layered): one instance.
#[allow(clippy::single_range_in_vec_init)]
pub const SKY_ONCE: [Range<u32>; 1] = [0..1];

/// Records one render pass: the sky (over `sky_instances`), then every call
/// over its instance range (layered rendering: the instance is the face, which
/// the vertex shader writes to gl_Layer; otherwise 0..1). Returns the
/// triangles drawn, each instance counted (once per view of a multiview pass).
pub fn record_view(
    cmd: &Cmd<'_>,
    target: &ViewTarget<'_>,
    inputs: &ViewInputs<'_>,
    view_index: u32,
    calls: &[(DrawCall, Range<u32>)],
    sky_instances: &[Range<u32>],
) -> u64 {
    cmd.begin_label(target.name);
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
    let push = |draw_index: u32| {
        let pc = PushConstants { view_index, draw_index };
        cmd.push_constants(
            inputs.layout,
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            bytemuck::bytes_of(&pc),
        );
    };
    let graphics = vk::PipelineBindPoint::GRAPHICS;
    cmd.begin_render_pass_in(
        target.render_pass,
        target.framebuffer,
        &clear,
        target.flip_y,
        target.area,
    );
    cmd.bind_sets(graphics, inputs.layout, 0, &inputs.sets, &[]);
    cmd.bind_pipeline(graphics, &inputs.pipelines.sky);
    push(0);
    for instances in sky_instances {
        cmd.draw(3, instances.clone());
    }
    // Nothing to draw (a probe that sees only the sky): bind nothing either.
    // Vertex buffers bound and never used warn under best practices at the
    // next draw without them (the next pass's sky).
    if !calls.is_empty() {
        cmd.bind_pipeline(graphics, &inputs.pipelines.mesh);
        cmd.bind_vertex_and_index_buffers(&inputs.meshes.vertices, &inputs.meshes.indices);
    }
    let mut triangles = 0;
    for (call, instances) in calls {
        let m = inputs.meshes.range(call.mesh, call.lod);
        push(call.draw_index);
        cmd.draw_indexed(m.index_count, instances.clone(), m.first_index, m.vertex_offset);
        triangles += (m.index_count / 3) as u64 * instances.len() as u64;
    }
    cmd.end_render_pass();
    cmd.end_label();
    triangles
}
