//! Every mesh of the scene in one vertex and one index buffer, for renderers
//! that rasterize (the reference traces triangles from the BVH instead).

use crate::error::Result;
use crate::scene::{Scene, Vertex};
use crate::vk::upload::{record_buffer_upload, StagingBytes};
use crate::vk::{Buffer, Device};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Where a mesh lies in the shared buffers.
#[derive(Debug, Clone, Copy)]
pub struct MeshRange {
    pub first_index: u32,
    pub index_count: u32,
    pub vertex_offset: i32,
}

pub struct GpuMeshes {
    pub vertices: Buffer,
    pub indices: Buffer,
    /// In `Scene::meshes` order, each mesh's levels of detail finest first
    /// (level 0 the mesh itself).
    pub ranges: Vec<Vec<MeshRange>>,
}

/// The bytes of one vertex in the vertex buffer.
pub const VERTEX_STRIDE: u32 = size_of::<Vertex>() as u32;

/// The vertex attributes as (location, format, byte offset), matching
/// glsl/include/mesh_vertex.glsl.
pub fn vertex_attributes() -> [(u32, vk::Format, u32); 3] {
    [
        (
            0,
            vk::Format::R32G32B32_SFLOAT,
            std::mem::offset_of!(Vertex, position) as u32,
        ),
        (
            1,
            vk::Format::R32G32B32_SFLOAT,
            std::mem::offset_of!(Vertex, normal) as u32,
        ),
        (2, vk::Format::R32G32_SFLOAT, std::mem::offset_of!(Vertex, uv) as u32),
    ]
}

impl GpuMeshes {
    /// Where level `lod` of mesh `mesh` lies (the plan names only levels
    /// the mesh has: `plan::lod`).
    pub fn range(&self, mesh: usize, lod: u8) -> MeshRange {
        self.ranges[mesh][lod as usize]
    }

    pub fn new(device: &Arc<Device>, scene: &Scene) -> Result<GpuMeshes> {
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut ranges = Vec::new();
        for m in &scene.meshes {
            let levels =
                std::iter::once((&m.vertices, &m.indices)).chain(m.lods.iter().map(|l| (&l.vertices, &l.indices)));
            let mut mesh_ranges = Vec::with_capacity(m.lods.len() + 1);
            for (level_vertices, level_indices) in levels {
                mesh_ranges.push(MeshRange {
                    first_index: indices.len() as u32,
                    index_count: level_indices.len() as u32,
                    vertex_offset: vertices.len() as i32,
                });
                vertices.extend_from_slice(level_vertices);
                indices.extend_from_slice(level_indices);
            }
            ranges.push(mesh_ranges);
        }
        let vertex_bytes: &[u8] = bytemuck::cast_slice(&vertices);
        let index_bytes: &[u8] = bytemuck::cast_slice(&indices);
        let gpu_buffer = |name: &str, bytes: &[u8], usage: vk::BufferUsageFlags| {
            Buffer::new(
                device,
                name,
                bytes.len() as u64,
                usage | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuOnly,
            )
        };
        let vertex_buffer = gpu_buffer("scene vertices", vertex_bytes, vk::BufferUsageFlags::VERTEX_BUFFER)?;
        let index_buffer = gpu_buffer("scene indices", index_bytes, vk::BufferUsageFlags::INDEX_BUFFER)?;
        let mut staging_bytes = StagingBytes::default();
        let vertex_offset = staging_bytes.push(vertex_bytes);
        let index_offset = staging_bytes.push(index_bytes);
        let staging = Buffer::with_data(
            device,
            "mesh staging",
            &staging_bytes.bytes,
            vk::BufferUsageFlags::TRANSFER_SRC,
        )?;
        device.submit_and_wait("upload meshes", |cmd| {
            record_buffer_upload(cmd, &staging, vertex_offset, vertex_bytes.len() as u64, &vertex_buffer);
            record_buffer_upload(cmd, &staging, index_offset, index_bytes.len() as u64, &index_buffer);
            // Vertex and index data are read by the passes that follow.
            cmd.memory_barrier(
                (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
                (
                    vk::PipelineStageFlags::VERTEX_INPUT,
                    vk::AccessFlags::VERTEX_ATTRIBUTE_READ | vk::AccessFlags::INDEX_READ,
                ),
            );
            Ok(())
        })?;
        Ok(GpuMeshes {
            vertices: vertex_buffer,
            indices: index_buffer,
            ranges,
        })
    }
}
