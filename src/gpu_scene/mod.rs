//! What every renderer of a scene needs on the GPU, and nothing of any
//! technique: textures, the environment and its SH, samplers, per-object
//! materials in object order, the main camera's view, the BVH, the meshes, the
//! cube-face and camera maths, and descriptor set 0 that shaders see them through.
//! The rasterizer (`render`) and the reference (`reference`) both stand on it.

pub mod bindings;
pub mod bvh;
pub mod camera;
pub mod mesh;
pub mod texture;
pub mod view;

use crate::error::{Error, Result};
use crate::scene::{EnvTexels, Environment, EnvironmentImage, Scene};
use crate::vk::{Binding, Buffer, Device, Sampler, SetWriter, Texture};
use ash::vk;
use bindings::*;
use bvh::BvhBuffers;
use std::sync::Arc;
use texture::{upload_textures, Upload};

/// The scene's textures, environment, samplers and materials on the GPU.
pub struct GpuScene {
    /// Material textures, in `Scene::textures` order.
    pub textures: Vec<Texture>,
    pub env_cube: Texture,
    pub env_equirect: Texture,
    /// 1x1 white texture for empty texture slots.
    pub white: Texture,
    pub repeat_sampler: Sampler,
    pub clamp_sampler: Sampler,
    pub equirect_sampler: Sampler,
    /// One `GpuMaterial` per object, in object order (materials never animate).
    pub materials: Buffer,
}

const BLACK: [u8; 4] = [0, 0, 0, 255];
const WHITE: [u8; 4] = [255; 4];

/// The uploads of `GpuScene`, in the order its fields take them: white, the
/// two environment images (1x1 black where unused), then the textures.
fn scene_uploads(scene: &Scene) -> Vec<Upload<'_>> {
    let mut uploads = vec![Upload::solid("placeholder white", &WHITE, 1)];
    uploads.push(match &scene.environment {
        Environment::Faces(faces) => environment_upload("environment cube", faces),
        _ => Upload::solid("environment cube (unused)", &BLACK, 6),
    });
    uploads.push(match &scene.environment {
        Environment::Equirect(img) => environment_upload("environment equirect", std::slice::from_ref(img)),
        _ => Upload::solid("environment equirect (unused)", &BLACK, 1),
    });
    for t in &scene.textures {
        uploads.push(Upload::srgb(
            format!("texture {}", t.path.display()),
            t.width,
            t.height,
            vec![&t.rgba8],
            true,
        ));
    }
    uploads
}

/// An environment's images (one, or six faces of one kind) as they were
/// loaded: 8-bit sRGB, or linear half floats (the loader refuses faces of
/// mixed kinds, so every layer is kept).
fn environment_upload<'a>(name: &str, images: &'a [EnvironmentImage]) -> Upload<'a> {
    let (w, h) = (images[0].width, images[0].height);
    match &images[0].texels {
        EnvTexels::Srgb8(_) => Upload::srgb(
            name.into(),
            w,
            h,
            images
                .iter()
                .filter_map(|i| match &i.texels {
                    EnvTexels::Srgb8(b) => Some(b.as_slice()),
                    EnvTexels::Half(_) => None,
                })
                .collect(),
            true,
        ),
        EnvTexels::Half(_) => Upload::half(
            format!("{name} (HDR)"),
            w,
            h,
            images
                .iter()
                .filter_map(|i| match &i.texels {
                    EnvTexels::Half(t) => Some(t.as_slice()),
                    EnvTexels::Srgb8(_) => None,
                })
                .collect(),
            true,
        ),
    }
}

impl GpuScene {
    pub fn new(device: &Arc<Device>, scene: &Scene) -> Result<GpuScene> {
        let limit = device.info.max_image_dimension_2d;
        for t in &scene.textures {
            if t.width > limit || t.height > limit {
                return Err(Error::BadInput(format!(
                    "{}: texture is {}x{}, above this device's maxImageDimension2D {limit}",
                    t.path.display(),
                    t.width,
                    t.height
                )));
            }
        }
        let mut textures = upload_textures(device, &scene_uploads(scene))?.into_iter();
        let mut next = || textures.next().expect("one texture per upload");
        let (white, env_cube, env_equirect) = (next(), next(), next());
        let materials = Buffer::with_data(
            device,
            "materials",
            bytemuck::cast_slice(&view::materials(scene)),
            vk::BufferUsageFlags::STORAGE_BUFFER,
        )?;
        // u wraps around the horizon, v stops at the poles.
        let equirect = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .address_mode_u(vk::SamplerAddressMode::REPEAT)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            // The sky reads the level its footprint needs (env_radiance_over).
            .mipmap_mode(vk::SamplerMipmapMode::LINEAR)
            .max_lod(vk::LOD_CLAMP_NONE);
        Ok(GpuScene {
            white,
            env_cube,
            env_equirect,
            textures: textures.collect(),
            repeat_sampler: Sampler::new(device, "repeat", vk::SamplerAddressMode::REPEAT, true)?,
            clamp_sampler: Sampler::new(device, "clamp", vk::SamplerAddressMode::CLAMP_TO_EDGE, true)?,
            equirect_sampler: Sampler::from_info(device, "equirect", &equirect)?,
            materials,
        })
    }
}

/// Set 0 as shaders see it, for `stages`; `tracing` adds the BVH's buffers.
pub fn scene_set_bindings(stages: vk::ShaderStageFlags, tracing: bool) -> Vec<Binding> {
    let sampler = vk::DescriptorType::COMBINED_IMAGE_SAMPLER;
    let storage = vk::DescriptorType::STORAGE_BUFFER;
    let mut b = vec![
        Binding::new(BINDING_FRAME, vk::DescriptorType::UNIFORM_BUFFER, 1, stages),
        Binding::new(BINDING_VIEWS, storage, 1, stages),
        Binding::new(BINDING_MATERIALS, storage, 1, stages),
        Binding::new(BINDING_TEXTURES, sampler, MAX_TEXTURES, stages),
        Binding::new(BINDING_ENV_CUBE, sampler, 1, stages),
        Binding::new(BINDING_ENV_EQUIRECT, sampler, 1, stages),
    ];
    if tracing {
        b.push(Binding::new(BINDING_BVH_NODES, storage, 1, stages));
        b.push(Binding::new(BINDING_TRIANGLES, storage, 1, stages));
    }
    b
}

/// What one frame's set 0 points at besides the `GpuScene`: the frame's
/// uniform block, its views, and the BVH where the layout traces.
pub struct SceneSetInputs<'a> {
    pub frame_uniforms: &'a Buffer,
    pub views: &'a Buffer,
    pub bvh: Option<&'a BvhBuffers>,
}

/// Writes set 0 (a set of a `scene_set_bindings` layout).
pub fn write_scene_set(device: &Device, set: vk::DescriptorSet, gpu: &GpuScene, inputs: &SceneSetInputs<'_>) {
    let textures: Vec<_> = (0..MAX_TEXTURES as usize)
        .map(|i| (gpu.textures.get(i).unwrap_or(&gpu.white).view, &gpu.repeat_sampler))
        .collect();
    let mut w = SetWriter::new(set)
        .buffer(BINDING_FRAME, vk::DescriptorType::UNIFORM_BUFFER, inputs.frame_uniforms)
        .buffer(BINDING_VIEWS, vk::DescriptorType::STORAGE_BUFFER, inputs.views)
        .buffer(BINDING_MATERIALS, vk::DescriptorType::STORAGE_BUFFER, &gpu.materials)
        .images(BINDING_TEXTURES, &textures)
        .images(BINDING_ENV_CUBE, &[(gpu.env_cube.view, &gpu.clamp_sampler)])
        .images(BINDING_ENV_EQUIRECT, &[(gpu.env_equirect.view, &gpu.equirect_sampler)]);
    if let Some(bvh) = inputs.bvh {
        w = w
            .buffer(BINDING_BVH_NODES, vk::DescriptorType::STORAGE_BUFFER, &bvh.nodes)
            .buffer(BINDING_TRIANGLES, vk::DescriptorType::STORAGE_BUFFER, &bvh.triangles);
    }
    w.write(device);
}

#[cfg(test)]
mod tests {
    use super::bvh::Bvh;
    use super::view::materials;
    use super::*;
    use crate::scene::RenderOverrides;
    use glam::Vec3;
    use std::path::Path;

    #[test]
    fn a_bvh_triangle_names_its_object_and_so_its_material() {
        // The contract trace.glsl relies on: triangle.p[0].w is the index of the
        // object it came from, and materials[that index] is that object's material.
        let text = r#"
            [camera]
            eye = [0.0, 1.0, 9.0]
            target = [0.0, 0.0, 0.0]
            [[object]]
            mesh = "cube"
            translate = [-3.0, 0.0, 0.0]
            material = { kind = "unlit", color = [1.0, 0.0, 0.0] }
            [[object]]
            mesh = "sphere"
            material = { kind = "mirror", tint = [0.5, 0.25, 0.125] }
            [[object]]
            mesh = "plane"
            translate = [0.0, -1.0, 0.0]
            scale = 4.0
            material = { kind = "lambert", color = [0.0, 0.0, 1.0] }
            [[object]]
            mesh = "cube"
            translate = [3.0, 0.5, 0.0]
            scale = 0.5
            material = { kind = "unlit", color = [0.0, 1.0, 0.0] }
        "#;
        let scene = Scene::parse(Path::new("contract.toml"), text, &RenderOverrides::default()).unwrap();
        let bvh = Bvh::build(&scene, scene.camera.eye);
        let mats = materials(&scene);
        assert_eq!(mats.len(), scene.objects.len());
        let mut per_object = vec![0usize; scene.objects.len()];
        for t in &bvh.triangles {
            let object = t.p[0].w.to_bits() as usize;
            let o = &scene.objects[object];
            per_object[object] += 1;
            // Its corners lie in that object's world bounds (eye-relative).
            let (lo, hi) = (
                (o.bounds.min - scene.camera.eye).as_vec3() - Vec3::splat(1e-4),
                (o.bounds.max - scene.camera.eye).as_vec3() + Vec3::splat(1e-4),
            );
            for p in &t.p {
                assert!(
                    p.truncate().cmpge(lo).all() && p.truncate().cmple(hi).all(),
                    "object {object}"
                );
            }
        }
        for (i, o) in scene.objects.iter().enumerate() {
            assert_eq!(
                per_object[i],
                scene.meshes[o.mesh].indices.len() / 3,
                "object {i}'s triangles"
            );
        }
        // Materials in object order, as the scene gave them.
        assert_eq!(mats[0].params.x, MATERIAL_UNLIT as i32);
        assert_eq!(mats[0].color, glam::Vec4::new(1.0, 0.0, 0.0, 1.0));
        assert_eq!(mats[1].params.x, MATERIAL_MIRROR as i32);
        assert_eq!(mats[1].color, glam::Vec4::new(0.5, 0.25, 0.125, 1.0));
        assert_eq!(mats[2].params.x, MATERIAL_LAMBERT as i32);
        assert_eq!(mats[3].color, glam::Vec4::new(0.0, 1.0, 0.0, 1.0));
        assert!(mats.iter().all(|m| m.params.y == -1), "no textures here");
    }
}
