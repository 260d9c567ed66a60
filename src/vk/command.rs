//! A command buffer being recorded, with the commands cubeflect records. The
//! methods take the wrappers (not raw handles) of what they use, so what a
//! command names is alive while it is recorded; the deletion queue keeps it
//! alive until the GPU has run the submission.

use super::buffer::Buffer;
use super::image::{Image, ImageState};
use super::pipeline::{Framebuffer, Pipeline, PipelineLayout, RenderPass};
use super::Device;
use ash::vk;
use std::ffi::CString;

pub struct Cmd<'a> {
    device: &'a Device,
    pub raw: vk::CommandBuffer,
}

/// A stage mask with the accesses made there.
pub type Access = (vk::PipelineStageFlags, vk::AccessFlags);

impl<'a> Cmd<'a> {
    pub(super) fn new(device: &'a Device, raw: vk::CommandBuffer) -> Cmd<'a> {
        Cmd { device, raw }
    }

    pub fn device(&self) -> &'a Device {
        self.device
    }

    fn d(&self) -> &ash::Device {
        &self.device.raw
    }

    /// Opens a named region (RenderDoc and validation messages show it).
    pub fn begin_label(&self, name: &str) {
        let Some(d) = self.device.debug_device() else { return };
        let Ok(name) = CString::new(name.replace('\0', " ")) else {
            return;
        };
        let label = vk::DebugUtilsLabelEXT::default().label_name(&name);
        // SAFETY: recording; the label's name outlives the call.
        unsafe { d.cmd_begin_debug_utils_label(self.raw, &label) };
    }

    pub fn end_label(&self) {
        if let Some(d) = self.device.debug_device() {
            // SAFETY: recording, after a begin_label.
            unsafe { d.cmd_end_debug_utils_label(self.raw) };
        }
    }

    /// A global memory barrier: writes of `src` made visible to `dst`.
    pub fn memory_barrier(&self, (src_stage, src_access): Access, (dst_stage, dst_access): Access) {
        let b = vk::MemoryBarrier::default()
            .src_access_mask(src_access)
            .dst_access_mask(dst_access);
        // SAFETY: recording, outside a render pass (callers' invariant).
        unsafe {
            self.d().cmd_pipeline_barrier(
                self.raw,
                src_stage,
                dst_stage,
                vk::DependencyFlags::empty(),
                &[b],
                &[],
                &[],
            )
        };
    }

    /// Makes transfer writes visible to the host once the submission has completed.
    pub fn host_read_barrier(&self) {
        self.memory_barrier(
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
            (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
        );
    }

    /// One image layout transition of `range` (synchronization 1).
    pub fn image_barrier(
        &self,
        image: &Image,
        range: vk::ImageSubresourceRange,
        before: ImageState,
        after: ImageState,
    ) {
        self.image_barrier_raw(image.raw, range, before, after);
    }

    /// As `image_barrier`, for an image not made by `Image` (a swapchain's).
    pub fn image_barrier_raw(
        &self,
        image: vk::Image,
        range: vk::ImageSubresourceRange,
        (old_layout, src_stage, src_access): ImageState,
        (new_layout, dst_stage, dst_access): ImageState,
    ) {
        let b = vk::ImageMemoryBarrier::default()
            .image(image)
            .subresource_range(range)
            .old_layout(old_layout)
            .new_layout(new_layout)
            .src_access_mask(src_access)
            .dst_access_mask(dst_access)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED);
        // SAFETY: recording, outside a render pass; the image is alive.
        unsafe {
            self.d().cmd_pipeline_barrier(
                self.raw,
                src_stage,
                dst_stage,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[b],
            )
        };
    }

    /// Begins `pass` on `framebuffer` (its whole extent) with these clears,
    /// and sets the viewport (`flip_y`: negative height, rows top to bottom)
    /// and the scissor to match.
    pub fn begin_render_pass(
        &self,
        pass: &RenderPass,
        framebuffer: &Framebuffer,
        clears: &[vk::ClearValue],
        flip_y: bool,
    ) {
        self.begin_render_pass_in(pass, framebuffer, clears, flip_y, None);
    }

    /// As `begin_render_pass`, rendering (and clearing) only `area` when
    /// given: the viewport still spans the whole framebuffer, the render
    /// area and the scissor are `area`; what lies outside is left undefined.
    pub fn begin_render_pass_in(
        &self,
        pass: &RenderPass,
        framebuffer: &Framebuffer,
        clears: &[vk::ClearValue],
        flip_y: bool,
        area: Option<vk::Rect2D>,
    ) {
        let full = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent: framebuffer.extent,
        };
        let area = area.unwrap_or(full);
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(pass.raw)
            .framebuffer(framebuffer.raw)
            .render_area(area)
            .clear_values(clears);
        let (w, h) = (full.extent.width as f32, full.extent.height as f32);
        let viewport = vk::Viewport {
            x: 0.0,
            y: if flip_y { h } else { 0.0 },
            width: w,
            height: if flip_y { -h } else { h },
            min_depth: 0.0,
            max_depth: 1.0,
        };
        // SAFETY: recording; the pass and framebuffer are alive and compatible.
        unsafe {
            self.d()
                .cmd_begin_render_pass(self.raw, &begin, vk::SubpassContents::INLINE);
            self.d().cmd_set_viewport(self.raw, 0, &[viewport]);
            self.d().cmd_set_scissor(self.raw, 0, &[area]);
        }
    }

    pub fn end_render_pass(&self) {
        // SAFETY: recording, inside a render pass begun above.
        unsafe { self.d().cmd_end_render_pass(self.raw) };
    }

    pub fn bind_pipeline(&self, bind_point: vk::PipelineBindPoint, pipeline: &Pipeline) {
        // SAFETY: recording; the pipeline is alive.
        unsafe { self.d().cmd_bind_pipeline(self.raw, bind_point, pipeline.raw) };
    }

    /// Binds `sets` from set number `first` on.
    pub fn bind_sets(
        &self,
        bind_point: vk::PipelineBindPoint,
        layout: &PipelineLayout,
        first: u32,
        sets: &[vk::DescriptorSet],
        dynamic_offsets: &[u32],
    ) {
        // SAFETY: recording; the sets come from live pools of this device.
        unsafe {
            self.d()
                .cmd_bind_descriptor_sets(self.raw, bind_point, layout.raw, first, sets, dynamic_offsets)
        };
    }

    pub fn push_constants(&self, layout: &PipelineLayout, stages: vk::ShaderStageFlags, bytes: &[u8]) {
        // SAFETY: recording; the layout declares this range.
        unsafe { self.d().cmd_push_constants(self.raw, layout.raw, stages, 0, bytes) };
    }

    pub fn bind_vertex_and_index_buffers(&self, vertices: &Buffer, indices: &Buffer) {
        // SAFETY: recording; both buffers are alive.
        unsafe {
            self.d().cmd_bind_vertex_buffers(self.raw, 0, &[vertices.raw], &[0]);
            self.d()
                .cmd_bind_index_buffer(self.raw, indices.raw, 0, vk::IndexType::UINT32);
        }
    }

    pub fn draw(&self, vertices: u32, instances: std::ops::Range<u32>) {
        // SAFETY: recording inside a render pass with a pipeline bound.
        unsafe {
            self.d()
                .cmd_draw(self.raw, vertices, instances.len() as u32, 0, instances.start)
        };
    }

    /// `instances`: gl_InstanceIndex runs over this range.
    pub fn draw_indexed(&self, indices: u32, instances: std::ops::Range<u32>, first_index: u32, vertex_offset: i32) {
        // SAFETY: as draw.
        unsafe {
            self.d().cmd_draw_indexed(
                self.raw,
                indices,
                instances.len() as u32,
                first_index,
                vertex_offset,
                instances.start,
            )
        };
    }

    pub fn dispatch(&self, x: u32, y: u32, z: u32) {
        // SAFETY: recording with a compute pipeline bound.
        unsafe { self.d().cmd_dispatch(self.raw, x, y, z) };
    }

    /// A compute dispatch whose group counts are three u32 at `offset` of `buffer`.
    pub fn dispatch_indirect(&self, buffer: &Buffer, offset: u64) {
        // SAFETY: recording with a compute pipeline bound; the buffer is alive
        // and made with INDIRECT_BUFFER usage.
        unsafe { self.d().cmd_dispatch_indirect(self.raw, buffer.raw, offset) };
    }

    /// Writes `data` (a multiple of 4 bytes, at most 65536) at `offset`.
    pub fn update_buffer(&self, buffer: &Buffer, offset: u64, data: &[u8]) {
        // SAFETY: recording outside a render pass; the buffer is alive and
        // made with TRANSFER_DST usage.
        unsafe { self.d().cmd_update_buffer(self.raw, buffer.raw, offset, data) };
    }

    pub fn fill_buffer(&self, buffer: &Buffer, value: u32) {
        // SAFETY: recording outside a render pass; the buffer is alive.
        unsafe { self.d().cmd_fill_buffer(self.raw, buffer.raw, 0, vk::WHOLE_SIZE, value) };
    }

    pub fn copy_buffer(&self, src: &Buffer, dst: &Buffer, regions: &[vk::BufferCopy]) {
        // SAFETY: recording; both buffers are alive.
        unsafe { self.d().cmd_copy_buffer(self.raw, src.raw, dst.raw, regions) };
    }

    /// Copies `layers` of mip 0 from an image in TRANSFER_SRC_OPTIMAL.
    pub fn copy_image_to_buffer(&self, image: &Image, layers: std::ops::Range<u32>, dst: &Buffer) {
        self.copy_level_to_buffer(image, layers, 0, dst);
    }

    /// Copies mip `level` of `layers`, tightly packed, to the start of `dst`.
    pub fn copy_level_to_buffer(&self, image: &Image, layers: std::ops::Range<u32>, level: u32, dst: &Buffer) {
        self.copy_level_to_buffer_in(image, layers, level, dst, vk::ImageLayout::TRANSFER_SRC_OPTIMAL);
    }

    /// As `copy_level_to_buffer`, the image in `layout` (TRANSFER_SRC_OPTIMAL or GENERAL).
    pub fn copy_level_to_buffer_in(
        &self,
        image: &Image,
        layers: std::ops::Range<u32>,
        level: u32,
        dst: &Buffer,
        layout: vk::ImageLayout,
    ) {
        let region = vk::BufferImageCopy {
            buffer_offset: 0,
            buffer_row_length: 0,
            buffer_image_height: 0,
            image_subresource: vk::ImageSubresourceLayers {
                aspect_mask: image.desc.aspect(),
                mip_level: level,
                base_array_layer: layers.start,
                layer_count: layers.len() as u32,
            },
            image_offset: vk::Offset3D::default(),
            image_extent: vk::Extent3D {
                width: (image.desc.width >> level).max(1),
                height: (image.desc.height >> level).max(1),
                depth: 1,
            },
        };
        // SAFETY: recording; both are alive; the caller made the layout `layout`.
        unsafe {
            self.d()
                .cmd_copy_image_to_buffer(self.raw, image.raw, layout, dst.raw, &[region])
        };
    }

    /// Clears `range` of a colour image in TRANSFER_DST_OPTIMAL to `color`.
    pub fn clear_color_image(&self, image: &Image, range: vk::ImageSubresourceRange, color: [f32; 4]) {
        self.clear_color_image_in(image, range, color, vk::ImageLayout::TRANSFER_DST_OPTIMAL);
    }

    /// As `clear_color_image`, the image in `layout` (TRANSFER_DST_OPTIMAL or GENERAL).
    pub fn clear_color_image_in(
        &self,
        image: &Image,
        range: vk::ImageSubresourceRange,
        color: [f32; 4],
        layout: vk::ImageLayout,
    ) {
        let value = vk::ClearColorValue { float32: color };
        // SAFETY: recording outside a render pass; the caller made the layout `layout`.
        unsafe {
            self.d()
                .cmd_clear_color_image(self.raw, image.raw, layout, &value, &[range])
        };
    }

    pub(super) fn copy_buffer_to_image(&self, src: &Buffer, image: &Image, regions: &[vk::BufferImageCopy]) {
        // SAFETY: recording; the caller made the layout TRANSFER_DST_OPTIMAL.
        unsafe {
            self.d().cmd_copy_buffer_to_image(
                self.raw,
                src.raw,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                regions,
            )
        };
    }

    pub(super) fn blit_within(&self, image: &Image, blit: vk::ImageBlit) {
        // SAFETY: recording; source level in TRANSFER_SRC, destination in TRANSFER_DST.
        unsafe {
            self.d().cmd_blit_image(
                self.raw,
                image.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[blit],
                vk::Filter::LINEAR,
            )
        };
    }

    pub(super) fn reset_queries(&self, pool: vk::QueryPool, first: u32, count: u32) {
        // SAFETY: recording outside a render pass; the pool is alive.
        unsafe { self.d().cmd_reset_query_pool(self.raw, pool, first, count) };
    }

    /// Copies query `query`'s 64-bit result to `dst` at `offset` (waiting on
    /// the GPU for the query, which this submission wrote earlier).
    pub(super) fn copy_query_result(&self, pool: vk::QueryPool, query: u32, dst: &Buffer, offset: u64) {
        // SAFETY: recording outside a render pass; the pool and buffer are alive.
        unsafe {
            self.d().cmd_copy_query_pool_results(
                self.raw,
                pool,
                query,
                1,
                dst.raw,
                offset,
                8,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        };
    }

    pub(super) fn write_timestamp(&self, pool: vk::QueryPool, query: u32) {
        // SAFETY: recording; the query was reset earlier in this submission.
        unsafe {
            self.d()
                .cmd_write_timestamp(self.raw, vk::PipelineStageFlags::BOTTOM_OF_PIPE, pool, query)
        };
    }
}
