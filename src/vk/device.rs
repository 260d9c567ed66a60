//! The Vulkan instance, device, queue, memory allocator and validation hook-up.
//! `Device` owns them all and is shared as `Arc<Device>` by every resource, so
//! it is dropped last: it waits for idle, drops the allocator, then the device.

use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator, AllocatorCreateDesc};
use gpu_allocator::MemoryLocation;
use std::ffi::{c_void, CStr, CString};
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

#[derive(Debug, Clone, Default)]
pub struct DeviceOptions {
    /// Turn on VK_LAYER_KHRONOS_validation; any warning or error it reports
    /// fails the next `submit_and_wait` / `check_validation`.
    pub validation: bool,
    /// Turn on hardware ray queries (VK_KHR_ray_query with acceleration
    /// structures and buffer device addresses) for the reference's second path.
    /// Refused with a reason when the device has none.
    pub ray_query: bool,
    /// Turn on the ray-tracing pipeline (VK_KHR_ray_tracing_pipeline, with
    /// acceleration structures) for the reference's third path.
    pub ray_tracing_pipeline: bool,
}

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
    pub max_push_constants_size: u32,
    pub max_per_stage_descriptor_samplers: u32,
    pub max_multiview_view_count: u32,
    pub timestamp_period_ns: f32,
    pub timestamp_valid_bits: u32,
    pub multiview: bool,
    pub shader_output_layer: bool,
    /// shaderSampledImageArrayDynamicIndexing; without it the fragment shader
    /// selects probes and textures with a switch over constant indices.
    pub dynamic_indexing: bool,
    pub ray_tracing_pipeline: bool,
    pub ray_query: bool,
    pub acceleration_structure: bool,
    pub validation: bool,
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
    /// Why this device cannot render probes with `strategy`, if it cannot.
    pub fn strategy_unsupported(&self, strategy: crate::scene::Strategy) -> Option<String> {
        use crate::scene::Strategy;
        match strategy {
            Strategy::PerFace => None,
            Strategy::Multiview if !self.multiview => {
                Some(format!("{} has no multiview (Vulkan 1.1 feature); use --strategy per-face or layered", self.name))
            }
            Strategy::Multiview if self.max_multiview_view_count < 6 => Some(format!(
                "{} renders at most {} views in a multiview pass, a cube needs 6; use --strategy per-face or layered",
                self.name, self.max_multiview_view_count
            )),
            Strategy::Multiview if self.quirks().broken_multiview => Some(format!(
                "{} ({}) puts every view of a multiview pass in layer 0 (a lavapipe bug before Mesa 25); \
                 use --strategy layered or per-face, or install Mesa 25 from bookworm-backports (scripts/setup.sh)",
                self.name, self.driver_info
            )),
            Strategy::Layered if !self.shader_output_layer => Some(format!(
                "{} cannot write gl_Layer from a vertex shader (shaderOutputLayer); use --strategy per-face or multiview",
                self.name
            )),
            Strategy::Layered if self.max_framebuffer_layers < 6 => {
                Some(format!("{} allows {} framebuffer layers, a cube needs 6", self.name, self.max_framebuffer_layers))
            }
            _ => None,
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
                    w.push("probes and textures picked by a switch (no shaderSampledImageArrayDynamicIndexing)");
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

pub struct Device {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub physical: vk::PhysicalDevice,
    pub raw: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub info: DeviceInfo,
    debug_instance: Option<ash::ext::debug_utils::Instance>,
    messenger: vk::DebugUtilsMessengerEXT,
    debug_device: Option<ash::ext::debug_utils::Device>,
    /// VK_KHR_acceleration_structure, when the device was made for ray queries.
    pub accel: Option<ash::khr::acceleration_structure::Device>,
    /// VK_KHR_ray_tracing_pipeline, when the device was made for it.
    pub rt: Option<ash::khr::ray_tracing_pipeline::Device>,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    command_pool: Mutex<vk::CommandPool>,
    /// Validation messages not yet reported. Boxed: the messenger holds its address.
    messages: Box<Mutex<Vec<String>>>,
}

unsafe extern "system" fn on_validation_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data; `user` is the boxed sink that
    // `Device` keeps alive until after the messenger is destroyed.
    let text = unsafe {
        let d = &*data;
        if d.p_message.is_null() {
            String::from("(no message)")
        } else {
            CStr::from_ptr(d.p_message).to_string_lossy().into_owned()
        }
    };
    let line = format!("[{severity:?} {types:?}] {text}");
    log::warn!("validation: {line}");
    let sink = unsafe { &*(user as *const Mutex<Vec<String>>) };
    if let Ok(mut v) = sink.lock() {
        v.push(line);
    }
    vk::FALSE
}

impl Device {
    pub fn new(options: &DeviceOptions) -> Result<Arc<Device>> {
        // SAFETY: loading libvulkan runs its initialisers; nothing else is in flight.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| {
            Error::NoDevice(format!(
                "cannot load the Vulkan loader ({e}); on Debian install libvulkan1 and mesa-vulkan-drivers (scripts/setup.sh does)"
            ))
        })?;
        let messages: Box<Mutex<Vec<String>>> = Box::new(Mutex::new(Vec::new()));

        let layers = unsafe { entry.enumerate_instance_layer_properties() }?;
        let has_layer = layers
            .iter()
            .any(|l| l.layer_name_as_c_str().ok() == Some(VALIDATION_LAYER));
        if options.validation && !has_layer {
            return Err(Error::NoDevice(
                "validation was asked for but VK_LAYER_KHRONOS_validation is not installed; on Debian install vulkan-validationlayers".into(),
            ));
        }
        let extensions = unsafe { entry.enumerate_instance_extension_properties(None) }?;
        let has_debug_utils = options.validation
            || extensions
                .iter()
                .any(|e| e.extension_name_as_c_str().ok() == Some(ash::ext::debug_utils::NAME));

        let mut layer_names = Vec::new();
        if options.validation {
            layer_names.push(VALIDATION_LAYER.as_ptr());
        }
        let mut ext_names = Vec::new();
        if has_debug_utils {
            ext_names.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        let app_name = CString::new("cubeflect").expect("no NUL in a literal");
        let app = vk::ApplicationInfo::default()
            .application_name(&app_name)
            .engine_name(&app_name)
            .api_version(vk::API_VERSION_1_3);
        let user_data = std::ptr::from_ref::<Mutex<Vec<String>>>(&messages)
            .cast_mut()
            .cast::<c_void>();
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(on_validation_message))
            .user_data(user_data);
        let mut instance_info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_names)
            .enabled_extension_names(&ext_names);
        if options.validation {
            // Also catches what the layer says while the instance is created and destroyed.
            instance_info = instance_info.push_next(&mut messenger_info);
        }
        let instance = unsafe { entry.create_instance(&instance_info, None) }.map_err(|e| {
            Error::NoDevice(format!(
                "vkCreateInstance failed ({e}); is a Vulkan driver installed? On Debian: mesa-vulkan-drivers (scripts/setup.sh)"
            ))
        })?;
        let debug_instance = has_debug_utils.then(|| ash::ext::debug_utils::Instance::new(&entry, &instance));
        let messenger = match (&debug_instance, options.validation) {
            (Some(d), true) => unsafe { d.create_debug_utils_messenger(&messenger_info, None) }?,
            _ => vk::DebugUtilsMessengerEXT::null(),
        };
        // From here on a failure must still destroy the instance.
        let destroy_instance = |e: Error| {
            unsafe {
                if let Some(d) = &debug_instance {
                    if messenger != vk::DebugUtilsMessengerEXT::null() {
                        d.destroy_debug_utils_messenger(messenger, None);
                    }
                }
                instance.destroy_instance(None);
            }
            e
        };
        let (physical, queue_family) = pick_physical_device(&instance).map_err(destroy_instance)?;
        let info = query_info(&instance, physical, options.validation);

        let mut f11 = vk::PhysicalDeviceVulkan11Features::default();
        let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
        let mut features = vk::PhysicalDeviceFeatures2::default()
            .push_next(&mut f11)
            .push_next(&mut f12);
        unsafe { instance.get_physical_device_features2(physical, &mut features) };
        let mut enable11 = vk::PhysicalDeviceVulkan11Features::default().multiview(f11.multiview == vk::TRUE);
        let mut enable12 =
            vk::PhysicalDeviceVulkan12Features::default().shader_output_layer(f12.shader_output_layer == vk::TRUE);
        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        // Mirrors index their probe and materials their texture with a value that
        // is uniform per draw (it comes from the draw's push constant).
        let core =
            vk::PhysicalDeviceFeatures::default().shader_sampled_image_array_dynamic_indexing(info.dynamic_indexing);
        let (ray_query, rt_pipeline) = (options.ray_query, options.ray_tracing_pipeline);
        if ray_query && !(info.ray_query && info.acceleration_structure) {
            return Err(destroy_instance(Error::BadInput(format!(
                "{} has no hardware ray queries (VK_KHR_ray_query, VK_KHR_acceleration_structure); use --backend compute",
                info.name
            ))));
        }
        if rt_pipeline && !(info.ray_tracing_pipeline && info.acceleration_structure) {
            return Err(destroy_instance(Error::BadInput(format!(
                "{} has no ray-tracing pipeline (VK_KHR_ray_tracing_pipeline, VK_KHR_acceleration_structure); use --backend compute",
                info.name
            ))));
        }
        let accelerated = ray_query || rt_pipeline;
        let mut rq_extensions = vec![
            ash::khr::acceleration_structure::NAME.as_ptr(),
            ash::khr::deferred_host_operations::NAME.as_ptr(),
        ];
        if ray_query {
            rq_extensions.push(ash::khr::ray_query::NAME.as_ptr());
        }
        if rt_pipeline {
            rq_extensions.push(ash::khr::ray_tracing_pipeline::NAME.as_ptr());
        }
        let mut accel_features =
            vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default().acceleration_structure(true);
        let mut rq_features = vk::PhysicalDeviceRayQueryFeaturesKHR::default().ray_query(true);
        let mut rt_features = vk::PhysicalDeviceRayTracingPipelineFeaturesKHR::default().ray_tracing_pipeline(true);
        if accelerated {
            enable12 = enable12.buffer_device_address(true);
        }
        let mut device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_features(&core)
            .push_next(&mut enable11)
            .push_next(&mut enable12);
        if accelerated {
            device_info = device_info
                .enabled_extension_names(&rq_extensions)
                .push_next(&mut accel_features);
        }
        if ray_query {
            device_info = device_info.push_next(&mut rq_features);
        }
        if rt_pipeline {
            device_info = device_info.push_next(&mut rt_features);
        }
        let raw =
            unsafe { instance.create_device(physical, &device_info, None) }.map_err(|e| destroy_instance(e.into()))?;
        let queue = unsafe { raw.get_device_queue(queue_family, 0) };
        let debug_device = has_debug_utils.then(|| ash::ext::debug_utils::Device::new(&instance, &raw));
        let accel = accelerated.then(|| ash::khr::acceleration_structure::Device::new(&instance, &raw));
        let rt = rt_pipeline.then(|| ash::khr::ray_tracing_pipeline::Device::new(&instance, &raw));
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: raw.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: accelerated,
            allocation_sizes: Default::default(),
        })
        .map_err(|e| {
            unsafe { raw.destroy_device(None) };
            destroy_instance(Error::Allocation {
                what: "allocator".into(),
                source: e,
            })
        })?;
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        let command_pool = unsafe { raw.create_command_pool(&pool_info, None) }?;
        let device = Device {
            entry,
            instance,
            physical,
            raw,
            queue,
            queue_family,
            info,
            debug_instance,
            messenger,
            debug_device,
            accel,
            rt,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            command_pool: Mutex::new(command_pool),
            messages,
        };
        device.check_validation()?;
        Ok(Arc::new(device))
    }

    /// Fails with every validation message reported since the last check.
    pub fn check_validation(&self) -> Result<()> {
        let mut m = self.messages.lock().unwrap_or_else(|p| p.into_inner());
        if m.is_empty() {
            Ok(())
        } else {
            Err(Error::Validation(std::mem::take(&mut *m)))
        }
    }

    /// Gives a Vulkan object a name that validation messages and captures show.
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(d) = &self.debug_device else { return };
        let Ok(name) = CString::new(name.replace('\0', " ")) else {
            return;
        };
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        // Naming is best effort: a failure changes nothing about rendering.
        let _ = unsafe { d.set_debug_utils_object_name(&info) };
    }

    /// Opens a named region in a command buffer (RenderDoc and validation show it).
    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        let Some(d) = &self.debug_device else { return };
        let Ok(name) = CString::new(name.replace('\0', " ")) else {
            return;
        };
        let label = vk::DebugUtilsLabelEXT::default().label_name(&name);
        unsafe { d.cmd_begin_debug_utils_label(cmd, &label) };
    }

    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        if let Some(d) = &self.debug_device {
            unsafe { d.cmd_end_debug_utils_label(cmd) };
        }
    }

    pub fn allocate(
        &self,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
    ) -> Result<Allocation> {
        let mut a = self.allocator.lock().unwrap_or_else(|p| p.into_inner());
        a.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        })
        .map_err(|source| Error::Allocation {
            what: name.to_string(),
            source,
        })
    }

    pub fn free(&self, allocation: Allocation) {
        let mut a = self.allocator.lock().unwrap_or_else(|p| p.into_inner());
        if let Err(e) = a.free(allocation) {
            log::error!("freeing GPU memory failed: {e}");
        }
    }

    /// Records commands with `record`, submits them and waits until the GPU is done,
    /// then reports any validation message. Every frame goes through here, so a
    /// resource dropped after it returns is no longer in use by the GPU.
    pub fn submit_and_wait<T>(&self, name: &str, record: impl FnOnce(vk::CommandBuffer) -> Result<T>) -> Result<T> {
        let pool = self.command_pool.lock().unwrap_or_else(|p| p.into_inner());
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(*pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        let cmd = unsafe { self.raw.allocate_command_buffers(&alloc) }?[0];
        self.set_name(cmd, name);
        let result: Result<T> = (|| {
            unsafe {
                self.raw.begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
            }?;
            let value = record(cmd)?;
            unsafe { self.raw.end_command_buffer(cmd) }?;
            let fence = unsafe { self.raw.create_fence(&vk::FenceCreateInfo::default(), None) }?;
            let cmds = [cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            let waited = unsafe {
                self.raw
                    .queue_submit(self.queue, &submit, fence)
                    .and_then(|_| self.raw.wait_for_fences(&[fence], true, u64::MAX))
            };
            unsafe { self.raw.destroy_fence(fence, None) };
            waited?;
            Ok(value)
        })();
        if result.is_err() {
            // The submission may not have run; make sure nothing still uses its resources.
            let _ = unsafe { self.raw.device_wait_idle() };
        }
        unsafe { self.raw.free_command_buffers(*pool, &[cmd]) };
        drop(pool);
        let value = result?;
        self.check_validation()?;
        Ok(value)
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        unsafe {
            let _ = self.raw.device_wait_idle();
            self.raw
                .destroy_command_pool(*self.command_pool.get_mut().unwrap_or_else(|p| p.into_inner()), None);
            // gpu-allocator frees its memory blocks here; it must go before the device.
            ManuallyDrop::drop(&mut self.allocator);
            self.raw.destroy_device(None);
            if let Some(d) = &self.debug_instance {
                if self.messenger != vk::DebugUtilsMessengerEXT::null() {
                    d.destroy_debug_utils_messenger(self.messenger, None);
                }
            }
            self.instance.destroy_instance(None);
        }
        let left = self.messages.get_mut().map(std::mem::take).unwrap_or_default();
        for m in left {
            log::error!("validation message at shutdown: {m}");
        }
    }
}

/// Picks a device that can render here (Vulkan 1.2 with a graphics queue):
/// `CUBEFLECT_DEVICE` (a substring of the name) if set, else discrete before
/// integrated before virtual before CPU.
fn pick_physical_device(instance: &ash::Instance) -> Result<(vk::PhysicalDevice, u32)> {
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

fn query_info(instance: &ash::Instance, pd: vk::PhysicalDevice, validation: bool) -> DeviceInfo {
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
    let exts = unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
    let has = |n: &CStr| exts.iter().any(|e| e.extension_name_as_c_str().ok() == Some(n));
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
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
        max_push_constants_size: props.limits.max_push_constants_size,
        max_per_stage_descriptor_samplers: props.limits.max_per_stage_descriptor_samplers,
        max_multiview_view_count: multiview.max_multiview_view_count,
        timestamp_period_ns: props.limits.timestamp_period,
        timestamp_valid_bits: families.first().map_or(0, |f| f.timestamp_valid_bits),
        multiview: f11.multiview == vk::TRUE,
        shader_output_layer: f12.shader_output_layer == vk::TRUE,
        dynamic_indexing,
        ray_tracing_pipeline: has(ash::khr::ray_tracing_pipeline::NAME),
        ray_query: has(ash::khr::ray_query::NAME),
        acceleration_structure: has(ash::khr::acceleration_structure::NAME),
        validation,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Strategy;

    fn lavapipe(driver_info: &str) -> DeviceInfo {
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
            max_push_constants_size: 256,
            max_per_stage_descriptor_samplers: 1 << 20,
            max_multiview_view_count: 6,
            timestamp_period_ns: 1.0,
            timestamp_valid_bits: 64,
            multiview: true,
            shader_output_layer: true,
            dynamic_indexing: true,
            ray_tracing_pipeline: false,
            ray_query: false,
            acceleration_structure: false,
            validation: false,
        }
    }

    #[test]
    fn mesa_versions_and_the_multiview_quirk() {
        let old = lavapipe("Mesa 22.3.6 (LLVM 15.0.6)");
        assert_eq!(old.mesa_version(), Some((22, 3, 6)));
        assert!(old.quirks().broken_multiview);
        assert!(old
            .strategy_unsupported(Strategy::Multiview)
            .unwrap()
            .contains("layer 0"));
        assert!(old.strategy_unsupported(Strategy::Layered).is_none());
        let new = lavapipe("Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)");
        assert_eq!(new.mesa_version(), Some((25, 0, 7)));
        assert!(!new.quirks().broken_multiview);
        let unknown = lavapipe("something else");
        assert_eq!(unknown.mesa_version(), None);
        assert!(
            unknown.quirks().broken_multiview,
            "an unknown lavapipe counts as broken"
        );
        let nvidia = DeviceInfo {
            driver_id: vk::DriverId::NVIDIA_PROPRIETARY,
            driver_info: "575.57.08".into(),
            ..lavapipe("")
        };
        assert!(!nvidia.quirks().broken_multiview);
    }

    #[test]
    fn strategies_a_device_cannot_do_say_why() {
        let mut d = lavapipe("Mesa 25.0.7");
        assert!(Strategy::ALL.iter().all(|s| d.strategy_unsupported(*s).is_none()));
        d.multiview = false;
        assert!(d
            .strategy_unsupported(Strategy::Multiview)
            .unwrap()
            .contains("has no multiview"));
        assert!(d.strategy_unsupported(Strategy::PerFace).is_none());
        d.multiview = true;
        d.max_multiview_view_count = 4;
        assert!(d
            .strategy_unsupported(Strategy::Multiview)
            .unwrap()
            .contains("at most 4 views"));
        d.shader_output_layer = false;
        assert!(d
            .strategy_unsupported(Strategy::Layered)
            .unwrap()
            .contains("shaderOutputLayer"));
    }
}
