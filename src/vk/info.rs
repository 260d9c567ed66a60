//! What a physical device is and can do: its name, driver, limits and features,
//! the driver bugs cubeflect knows of, and the choice of device.

use crate::error::{Error, Result};
use ash::vk;
use std::ffi::CStr;

/// What `cubeflect info` prints and what the renderer checks sizes against.
#[derive(Debug, Clone)]
pub struct DeviceInfo {
    pub name: String,
    pub device_type: vk::PhysicalDeviceType,
    pub api_version: u32,
    pub driver_id: vk::DriverId,
    pub driver_name: String,
    pub driver_info: String,
    pub driver_version: u32,
    pub max_image_dimension_2d: u32,
    pub max_image_dimension_cube: u32,
    pub max_framebuffer_width: u32,
    pub max_framebuffer_height: u32,
    pub max_framebuffer_layers: u32,
    pub max_image_array_layers: u32,
    /// imageCubeArray: samplerCubeArray (the probes live in one).
    pub image_cube_array: bool,
    pub max_push_constants_size: u32,
    pub max_per_stage_descriptor_samplers: u32,
    pub max_multiview_view_count: u32,
    pub timestamp_period_ns: f32,
    pub timestamp_valid_bits: u32,
    pub multiview: bool,
    pub shader_output_layer: bool,
    /// shaderSampledImageArrayDynamicIndexing; without it the fragment shader
    /// selects textures with a switch over constant indices.
    pub dynamic_indexing: bool,
    /// fragmentStoresAndAtomics: lookup "hybrid"'s main pass appends its
    /// mirror rays to a list for the march pass (which lists what the probes
    /// cannot answer for the trace pass); without it, it marches and traces
    /// them itself.
    pub fragment_stores: bool,
    pub ray_tracing_pipeline: bool,
    pub ray_query: bool,
    pub acceleration_structure: bool,
    pub validation: bool,
    /// The largest device-local memory heap, in bytes.
    pub device_local_heap_bytes: u64,
    pub max_storage_buffer_range: u32,
    pub min_uniform_buffer_offset_alignment: u64,
}

/// Driver bugs cubeflect knows of, detected from the driver's ID and version.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Quirks {
    /// Lavapipe before Mesa 25 (seen on Debian 12's 22.3.6) puts every view of
    /// a multiview pass in layer 0. Also writing `gl_Layer = gl_ViewIndex` in
    /// the vertex shader routes each view to its layer in small tests, but on
    /// real scenes (depth, many draws) objects of one face still appear in
    /// another (seen on 22.3.6 with cubeflect's own scenes), so multiview is
    /// refused there. 25.0.7 is the first version seen correct; versions between
    /// are not known and count as broken.
    pub broken_multiview: bool,
}

fn version(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

impl DeviceInfo {
    /// A lavapipe-like device for unit tests of decisions made from its info.
    #[cfg(test)]
    pub(crate) fn lavapipe_for_tests(driver_info: &str) -> DeviceInfo {
        DeviceInfo {
            name: "llvmpipe".into(),
            device_type: vk::PhysicalDeviceType::CPU,
            api_version: vk::API_VERSION_1_3,
            driver_id: vk::DriverId::MESA_LLVMPIPE,
            driver_name: "llvmpipe".into(),
            driver_info: driver_info.into(),
            driver_version: 1,
            max_image_dimension_2d: 16384,
            max_image_dimension_cube: 16384,
            max_framebuffer_width: 16384,
            max_framebuffer_height: 16384,
            max_framebuffer_layers: 2048,
            max_image_array_layers: 2048,
            image_cube_array: true,
            max_push_constants_size: 256,
            max_per_stage_descriptor_samplers: 1 << 20,
            max_multiview_view_count: 6,
            timestamp_period_ns: 1.0,
            timestamp_valid_bits: 64,
            multiview: true,
            shader_output_layer: true,
            dynamic_indexing: true,
            fragment_stores: true,
            ray_tracing_pipeline: false,
            ray_query: false,
            acceleration_structure: false,
            validation: false,
            device_local_heap_bytes: 1 << 30,
            max_storage_buffer_range: u32::MAX,
            min_uniform_buffer_offset_alignment: 16,
        }
    }

    /// Lines of `name: value`, for `cubeflect info`.
    pub fn report(&self) -> Vec<(String, String)> {
        let yes = |b: bool| if b { "yes" } else { "no" }.to_string();
        vec![
            ("device".into(), self.name.clone()),
            ("type".into(), format!("{:?}", self.device_type)),
            ("Vulkan".into(), version(self.api_version)),
            (
                "driver".into(),
                format!("{} ({:?}) {}", self.driver_name, self.driver_id, self.driver_info),
            ),
            ("driver version".into(), self.driver_version_string()),
            ("validation".into(), yes(self.validation)),
            ("workarounds".into(), {
                let mut w = Vec::new();
                if self.quirks().broken_multiview {
                    w.push("multiview refused (lavapipe before Mesa 25 puts every view in layer 0)");
                }
                if !self.dynamic_indexing {
                    w.push("textures picked by a switch (no shaderSampledImageArrayDynamicIndexing)");
                }
                if w.is_empty() {
                    "none".to_string()
                } else {
                    w.join("; ")
                }
            }),
            ("maxImageDimension2D".into(), self.max_image_dimension_2d.to_string()),
            (
                "maxImageDimensionCube".into(),
                self.max_image_dimension_cube.to_string(),
            ),
            (
                "maxFramebufferWidth x Height".into(),
                format!("{} x {}", self.max_framebuffer_width, self.max_framebuffer_height),
            ),
            ("maxFramebufferLayers".into(), self.max_framebuffer_layers.to_string()),
            (
                "maxImageArrayLayers".into(),
                format!(
                    "{} (cube arrays: {})",
                    self.max_image_array_layers,
                    yes(self.image_cube_array)
                ),
            ),
            ("maxPushConstantsSize".into(), self.max_push_constants_size.to_string()),
            (
                "maxPerStageDescriptorSamplers".into(),
                self.max_per_stage_descriptor_samplers.to_string(),
            ),
            (
                "multiview".into(),
                format!(
                    "{} (maxMultiviewViewCount {})",
                    yes(self.multiview),
                    self.max_multiview_view_count
                ),
            ),
            ("shaderOutputLayer".into(), yes(self.shader_output_layer)),
            (
                "timestamps".into(),
                format!(
                    "period {} ns, {} valid bits",
                    self.timestamp_period_ns, self.timestamp_valid_bits
                ),
            ),
            (
                "ray tracing".into(),
                format!(
                    "pipeline {}, ray query {}, acceleration structure {}",
                    yes(self.ray_tracing_pipeline),
                    yes(self.ray_query),
                    yes(self.acceleration_structure)
                ),
            ),
        ]
    }

    /// "Mesa 25.0.7-2~bpo12+1" in the driver info gives (25, 0, 7).
    pub fn mesa_version(&self) -> Option<(u32, u32, u32)> {
        let rest = &self.driver_info[self.driver_info.find("Mesa ")? + 5..];
        let mut parts = rest.split(|c: char| !c.is_ascii_digit()).map(str::parse::<u32>);
        match (parts.next(), parts.next(), parts.next()) {
            (Some(Ok(a)), Some(Ok(b)), Some(Ok(c))) => Some((a, b, c)),
            (Some(Ok(a)), Some(Ok(b)), _) => Some((a, b, 0)),
            _ => None,
        }
    }

    pub fn quirks(&self) -> Quirks {
        let lavapipe = self.driver_id == vk::DriverId::MESA_LLVMPIPE;
        Quirks {
            broken_multiview: lavapipe && self.mesa_version().is_none_or(|v| v < (25, 0, 0)),
        }
    }

    /// Mesa and most drivers pack VK_MAKE_API_VERSION; NVIDIA uses 10.8.8.6 bits.
    pub fn driver_version_string(&self) -> String {
        let v = self.driver_version;
        if self.driver_id == vk::DriverId::NVIDIA_PROPRIETARY {
            format!("{}.{}.{}", v >> 22, (v >> 14) & 0xff, (v >> 6) & 0xff)
        } else {
            version(v)
        }
    }
}

/// Picks a device that can render here (Vulkan 1.2 with a graphics queue):
/// `CUBEFLECT_DEVICE` (a substring of the name) if set, else discrete before
/// integrated before virtual before CPU.
pub(super) fn pick_physical_device(instance: &ash::Instance) -> Result<(vk::PhysicalDevice, u32)> {
    let devices = unsafe { instance.enumerate_physical_devices() }?;
    let wanted = std::env::var("CUBEFLECT_DEVICE").ok().filter(|s| !s.is_empty());
    let mut candidates = Vec::new();
    let mut seen = Vec::new();
    for pd in devices {
        let props = unsafe { instance.get_physical_device_properties(pd) };
        let name = props
            .device_name_as_c_str()
            .map(|c| c.to_string_lossy().into_owned())
            .unwrap_or_default();
        seen.push(format!("{name} (Vulkan {})", version(props.api_version)));
        if props.api_version < vk::API_VERSION_1_2 {
            continue;
        }
        if let Some(w) = &wanted {
            if !name.contains(w.as_str()) {
                continue;
            }
        }
        let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
        let Some(qf) = families.iter().position(|f| {
            f.queue_flags
                .contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE)
        }) else {
            continue;
        };
        let rank = match props.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        };
        candidates.push((rank, pd, qf as u32));
    }
    candidates.sort_by_key(|c| c.0);
    candidates.first().map(|&(_, pd, qf)| (pd, qf)).ok_or_else(|| {
        Error::NoDevice(format!(
            "no Vulkan 1.2 device with a graphics queue{} (found: {}); on Debian install mesa-vulkan-drivers for lavapipe (scripts/setup.sh)",
            wanted.map(|w| format!(" named like CUBEFLECT_DEVICE=\"{w}\"")).unwrap_or_default(),
            if seen.is_empty() { "none".to_string() } else { seen.join(", ") }
        ))
    })
}

/// What the device offers; `queue_family` is the family it will run on (its
/// timestamps' valid bits are that family's).
pub(super) fn query_info(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
    queue_family: u32,
    validation: bool,
) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut multiview = vk::PhysicalDeviceMultiviewProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default()
        .push_next(&mut driver)
        .push_next(&mut multiview);
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let props = props2.properties;
    let mut f11 = vk::PhysicalDeviceVulkan11Features::default();
    let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut features = vk::PhysicalDeviceFeatures2::default()
        .push_next(&mut f11)
        .push_next(&mut f12);
    unsafe { instance.get_physical_device_features2(pd, &mut features) };
    let dynamic_indexing = features.features.shader_sampled_image_array_dynamic_indexing == vk::TRUE;
    let fragment_stores = features.features.fragment_stores_and_atomics == vk::TRUE;
    let exts = unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
    let has = |n: &CStr| exts.iter().any(|e| e.extension_name_as_c_str().ok() == Some(n));
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    // SAFETY: a plain query of a physical device of this instance.
    let memory = unsafe { instance.get_physical_device_memory_properties(pd) };
    let heap = memory.memory_heaps[..memory.memory_heap_count as usize]
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(0);
    let c = |s: Result<&CStr, _>| s.map(|c: &CStr| c.to_string_lossy().into_owned()).unwrap_or_default();
    DeviceInfo {
        name: c(props.device_name_as_c_str()),
        device_type: props.device_type,
        api_version: props.api_version,
        driver_id: driver.driver_id,
        driver_name: c(driver.driver_name_as_c_str()),
        driver_info: c(driver.driver_info_as_c_str()),
        driver_version: props.driver_version,
        max_image_dimension_2d: props.limits.max_image_dimension2_d,
        max_image_dimension_cube: props.limits.max_image_dimension_cube,
        max_framebuffer_width: props.limits.max_framebuffer_width,
        max_framebuffer_height: props.limits.max_framebuffer_height,
        max_framebuffer_layers: props.limits.max_framebuffer_layers,
        max_image_array_layers: props.limits.max_image_array_layers,
        image_cube_array: features.features.image_cube_array == vk::TRUE,
        max_push_constants_size: props.limits.max_push_constants_size,
        max_per_stage_descriptor_samplers: props.limits.max_per_stage_descriptor_samplers,
        max_multiview_view_count: multiview.max_multiview_view_count,
        timestamp_period_ns: props.limits.timestamp_period,
        timestamp_valid_bits: families
            .get(queue_family as usize)
            .map_or(0, |f| f.timestamp_valid_bits),
        multiview: f11.multiview == vk::TRUE,
        shader_output_layer: f12.shader_output_layer == vk::TRUE,
        dynamic_indexing,
        fragment_stores,
        ray_tracing_pipeline: has(ash::khr::ray_tracing_pipeline::NAME),
        ray_query: has(ash::khr::ray_query::NAME),
        acceleration_structure: has(ash::khr::acceleration_structure::NAME),
        validation,
        device_local_heap_bytes: heap,
        max_storage_buffer_range: props.limits.max_storage_buffer_range,
        min_uniform_buffer_offset_alignment: props.limits.min_uniform_buffer_offset_alignment,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesa_versions_and_the_multiview_quirk() {
        let old = DeviceInfo::lavapipe_for_tests("Mesa 22.3.6 (LLVM 15.0.6)");
        assert_eq!(old.mesa_version(), Some((22, 3, 6)));
        assert!(old.quirks().broken_multiview);
        let new = DeviceInfo::lavapipe_for_tests("Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)");
        assert_eq!(new.mesa_version(), Some((25, 0, 7)));
        assert!(!new.quirks().broken_multiview);
        let unknown = DeviceInfo::lavapipe_for_tests("something else");
        assert_eq!(unknown.mesa_version(), None);
        assert!(
            unknown.quirks().broken_multiview,
            "an unknown lavapipe counts as broken"
        );
        let nvidia = DeviceInfo {
            driver_id: vk::DriverId::NVIDIA_PROPRIETARY,
            driver_info: "575.57.08".into(),
            ..DeviceInfo::lavapipe_for_tests("")
        };
        assert!(!nvidia.quirks().broken_multiview);
    }
}
