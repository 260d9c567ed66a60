//! The logical device, its queue, memory allocator, deletion queue and the
//! timeline of submissions. `Device` is shared as `Arc<Device>` by every
//! resource, so it is dropped last: it waits for idle, destroys what was
//! retired, drops the allocator, then the device, then the instance.

use super::census::{Census, HandleKind};
use super::deletion::{DeletionQueue, Retired};
use super::info::{pick_physical_device, query_info, DeviceInfo};
use super::instance::{Instance, MessageSink};
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator, AllocatorCreateDesc};
use gpu_allocator::MemoryLocation;
use std::ffi::{CStr, CString};
use std::mem::ManuallyDrop;
use std::ops::Deref;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

#[derive(Debug, Clone, Default)]
pub struct DeviceOptions {
    /// Turn on VK_LAYER_KHRONOS_validation; any warning or error it reports
    /// fails the next submission, `wait` or `check_validation`.
    pub validation: bool,
    /// With `validation`: the layer's core checks only, without hazard
    /// tracking and best practices. Only for the 2000-frame endurance test:
    /// layer 1.3.239 runs a queue thread per state tracker (each feature adds
    /// one), and over such a run they race and corrupt the heap (seen in 2 of
    /// 9 runs, in the layer's own thread). Every other run has them on.
    pub core_checks_only: bool,
    /// Turn on hardware ray queries (VK_KHR_ray_query with acceleration
    /// structures and buffer device addresses). Refused with a reason when the
    /// device has none.
    pub ray_query: bool,
    /// Turn on the ray-tracing pipeline (VK_KHR_ray_tracing_pipeline, with
    /// acceleration structures).
    pub ray_tracing_pipeline: bool,
    /// The instance extensions a window's surface needs (`ash_window`'s list);
    /// non-empty also turns on VK_KHR_swapchain.
    pub window_extensions: Vec<&'static CStr>,
}

/// The `ash::Device`, destroyed when dropped. `Device` declares it after
/// everything made from it, so it goes after them and before the instance.
pub struct LogicalDevice(ash::Device);

impl Deref for LogicalDevice {
    type Target = ash::Device;
    fn deref(&self) -> &ash::Device {
        &self.0
    }
}

impl Drop for LogicalDevice {
    fn drop(&mut self) {
        // SAFETY: every child object was destroyed before (Device::drop, or the
        // error path of Device::new, which made none yet).
        unsafe { self.0.destroy_device(None) };
    }
}

/// The serial of one queue submission: the timeline semaphore reaches it when
/// the GPU has finished that submission and every earlier one.
pub type Serial = u64;

/// Locks a mutex even if a panic poisoned it: the data (handles, counters) stays
/// consistent because no critical section here can panic half-way.
pub(super) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

pub struct Device {
    pub info: DeviceInfo,
    pub physical: vk::PhysicalDevice,
    pub queue_family: u32,
    pub(super) queue: vk::Queue,
    debug_device: Option<ash::ext::debug_utils::Device>,
    /// VK_KHR_acceleration_structure, when the device was made for ray tracing.
    pub accel: Option<ash::khr::acceleration_structure::Device>,
    /// VK_KHR_ray_tracing_pipeline, when the device was made for it.
    pub rt: Option<ash::khr::ray_tracing_pipeline::Device>,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    /// Command buffers of every submission; freed through the deletion queue.
    pub(super) command_pool: Mutex<vk::CommandPool>,
    /// Signalled to a submission's serial when it completes.
    pub(super) timeline: vk::Semaphore,
    /// The serial of the last submission. Its lock also guards the queue,
    /// which Vulkan wants externally synchronised.
    pub(super) submitted: Mutex<Serial>,
    deletions: Mutex<DeletionQueue>,
    /// Allocations left before one is made to fail (tests; u64::MAX: never).
    allocation_budget: AtomicU64,
    /// Live handles by kind (the wrappers count what they create).
    pub(crate) census: Census,
    // Declared last: dropped after Device::drop has destroyed every child.
    pub raw: LogicalDevice,
    pub instance: Instance,
}

impl Device {
    pub fn new(options: &DeviceOptions) -> Result<Arc<Device>> {
        let instance = Instance::new(options.validation, options.core_checks_only, &options.window_extensions)?;
        let (physical, queue_family) = pick_physical_device(&instance.raw)?;
        let info = query_info(&instance.raw, physical, queue_family, options.validation);
        let raw = create_logical_device(&instance, physical, queue_family, &info, options)?;
        let accelerated = options.ray_query || options.ray_tracing_pipeline;
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.raw.clone(),
            device: (*raw).clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: accelerated,
            allocation_sizes: Default::default(),
        })
        .map_err(|e| Error::Allocation {
            what: "allocator".into(),
            source: e,
        })?;
        // SAFETY: the queue family and index were used to create the device.
        let queue = unsafe { raw.get_device_queue(queue_family, 0) };
        let debug_device = instance
            .debug_utils
            .then(|| ash::ext::debug_utils::Device::new(&instance.raw, &raw));
        let accel = accelerated.then(|| ash::khr::acceleration_structure::Device::new(&instance.raw, &raw));
        let rt = options
            .ray_tracing_pipeline
            .then(|| ash::khr::ray_tracing_pipeline::Device::new(&instance.raw, &raw));
        // Owned from here on: Device::drop cleans up whatever the steps below
        // made before one of them fails (null handles are skipped).
        let mut device = Device {
            info,
            physical,
            queue_family,
            queue,
            debug_device,
            accel,
            rt,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            command_pool: Mutex::new(vk::CommandPool::null()),
            timeline: vk::Semaphore::null(),
            submitted: Mutex::new(0),
            deletions: Mutex::new(DeletionQueue::default()),
            allocation_budget: AtomicU64::new(u64::MAX),
            census: Census::default(),
            raw,
            instance,
        };
        let pool_info = vk::CommandPoolCreateInfo::default().queue_family_index(queue_family);
        // SAFETY: valid create infos on a live device.
        *device.command_pool.get_mut().unwrap_or_else(|p| p.into_inner()) =
            unsafe { device.raw.create_command_pool(&pool_info, None) }?;
        let mut timeline_type = vk::SemaphoreTypeCreateInfo::default()
            .semaphore_type(vk::SemaphoreType::TIMELINE)
            .initial_value(0);
        // SAFETY: as above.
        device.timeline = unsafe {
            device
                .raw
                .create_semaphore(&vk::SemaphoreCreateInfo::default().push_next(&mut timeline_type), None)
        }?;
        device.census.created(HandleKind::Semaphore, 1);
        device.set_name(device.timeline, "submission timeline");
        device.check_validation()?;
        Ok(Arc::new(device))
    }

    /// Fails with every validation message reported since the last check.
    pub fn check_validation(&self) -> Result<()> {
        let mut m = lock(&self.instance.messages);
        if m.is_empty() {
            Ok(())
        } else {
            Err(Error::Validation(std::mem::take(&mut *m)))
        }
    }

    /// Destroys the device, which must be the last reference (every resource
    /// made from it dropped before), and fails with whatever validation said up
    /// to and including its destruction: there the layer names every object
    /// left alive. A command's last step before it writes its output.
    pub fn close(device: Arc<Device>) -> Result<()> {
        let sink = device.validation_sink();
        let others = Arc::strong_count(&device) - 1;
        drop(device);
        let mut messages = std::mem::take(&mut *lock(&sink));
        if others > 0 {
            // An invariant of the callers, not a user's error; reported like a
            // leak, since the device's own leak check cannot run yet.
            messages.push(format!(
                "the device was closed while {others} other reference(s) to it were alive"
            ));
        }
        if messages.is_empty() {
            Ok(())
        } else {
            Err(Error::Validation(messages))
        }
    }

    /// The validation messages' sink, which outlives the device: what the layer
    /// says while the device is destroyed (objects never destroyed) lands here.
    pub fn validation_sink(&self) -> MessageSink {
        self.instance.messages.clone()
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
        // SAFETY: the handle belongs to this device.
        let _ = unsafe { d.set_debug_utils_object_name(&info) };
    }

    pub(super) fn debug_device(&self) -> Option<&ash::ext::debug_utils::Device> {
        self.debug_device.as_ref()
    }

    pub fn allocate(
        &self,
        name: &str,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
    ) -> Result<Allocation> {
        let budget = self.allocation_budget.load(Ordering::Relaxed);
        if budget != u64::MAX {
            if budget == 0 {
                return Err(Error::Allocation {
                    what: format!("{name} (failure injected by a test)"),
                    source: gpu_allocator::AllocationError::OutOfMemory,
                });
            }
            self.allocation_budget.store(budget - 1, Ordering::Relaxed);
        }
        lock(&self.allocator)
            .allocate(&AllocationCreateDesc {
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

    /// Test hook: the next `n` allocations succeed and every one after fails,
    /// until `n = u64::MAX` lifts the limit. Used to show that a resource whose
    /// construction fails half-way leaks nothing.
    pub fn fail_allocations_after(&self, n: u64) {
        self.allocation_budget.store(n, Ordering::Relaxed);
    }

    /// Live Vulkan handles by kind, as the wrappers counted them (created
    /// minus destroyed; retired objects count until they are destroyed).
    pub fn live_handles(&self) -> Vec<(HandleKind, i64)> {
        self.census.snapshot()
    }

    /// Handles retired and waiting in the deletion queue, by kind (counted
    /// in `live_handles` until the GPU is done with them).
    pub fn retired_handles(&self) -> Vec<(HandleKind, i64)> {
        lock(&self.deletions).handles()
    }

    /// How many allocations are live (for leak checks).
    pub fn live_allocations(&self) -> usize {
        lock(&self.allocator).generate_report().allocations.len()
    }

    /// Bytes of device memory the allocator holds: (in live allocations,
    /// reserved in its memory blocks).
    pub fn memory_bytes(&self) -> (u64, u64) {
        let r = lock(&self.allocator).generate_report();
        (r.total_allocated_bytes, r.total_capacity_bytes)
    }

    /// Objects retired but not yet destroyed (their submissions still run).
    pub fn pending_deletions(&self) -> usize {
        lock(&self.deletions).len()
    }

    /// Hands an object to the deletion queue: it is destroyed once every
    /// submission made so far has completed.
    pub fn retire(&self, object: Retired) {
        let serial = *lock(&self.submitted);
        lock(&self.deletions).push(serial, object);
    }

    /// The serial of the latest submission the GPU has finished.
    pub fn completed(&self) -> Result<Serial> {
        // SAFETY: the timeline semaphore lives as long as the device.
        Ok(unsafe { self.raw.get_semaphore_counter_value(self.timeline) }?)
    }

    /// Destroys every retired object whose submissions have completed.
    pub fn collect(&self) -> Result<()> {
        let completed = self.completed()?;
        self.destroy_done(completed);
        Ok(())
    }

    fn destroy_done(&self, completed: Serial) {
        let done = lock(&self.deletions).take_done(completed);
        for object in done {
            self.destroy(object);
        }
    }

    fn destroy(&self, object: Retired) {
        for (kind, n) in object.kinds() {
            self.census.destroyed(kind, n);
        }
        let d = &self.raw;
        // SAFETY: the object's owner is gone and the GPU has finished every
        // submission that could use it (the deletion queue's contract).
        unsafe {
            match object {
                Retired::Buffer(b, a) => {
                    d.destroy_buffer(b, None);
                    self.free(a);
                }
                Retired::Image(i, views, a) => {
                    for v in views {
                        d.destroy_image_view(v, None);
                    }
                    d.destroy_image(i, None);
                    self.free(a);
                }
                Retired::Sampler(s) => d.destroy_sampler(s, None),
                Retired::ShaderModule(m) => d.destroy_shader_module(m, None),
                Retired::RenderPass(p) => d.destroy_render_pass(p, None),
                Retired::Framebuffer(f) => d.destroy_framebuffer(f, None),
                Retired::Pipeline(p) => d.destroy_pipeline(p, None),
                Retired::PipelineLayout(l) => d.destroy_pipeline_layout(l, None),
                Retired::DescriptorSetLayout(l) => d.destroy_descriptor_set_layout(l, None),
                Retired::DescriptorPool(p) => d.destroy_descriptor_pool(p, None),
                Retired::QueryPool(q) => d.destroy_query_pool(q, None),
                Retired::AccelerationStructure(a) => {
                    if let Some(ext) = &self.accel {
                        ext.destroy_acceleration_structure(a, None);
                    }
                }
                Retired::CommandBuffer(c) => d.free_command_buffers(*lock(&self.command_pool), &[c]),
                Retired::Semaphore(s) => d.destroy_semaphore(s, None),
            }
        }
    }

    fn free(&self, allocation: Option<Allocation>) {
        if let Some(a) = allocation {
            if let Err(e) = lock(&self.allocator).free(a) {
                log::error!("freeing GPU memory failed: {e}");
            }
        }
    }

    /// Runs `f` with the queue, which Vulkan wants externally synchronised
    /// (a present goes through here), holding the submission lock.
    pub fn with_queue<R>(&self, f: impl FnOnce(vk::Queue) -> R) -> R {
        let _submitted = lock(&self.submitted);
        f(self.queue)
    }

    /// The serial of the last submission.
    pub fn last_submitted(&self) -> Serial {
        *lock(&self.submitted)
    }

    /// Waits until the GPU has finished submission `serial` (and every earlier
    /// one), destroys what that frees and reports validation messages.
    pub fn wait(&self, serial: Serial) -> Result<()> {
        let semaphores = [self.timeline];
        let values = [serial];
        let info = vk::SemaphoreWaitInfo::default().semaphores(&semaphores).values(&values);
        // SAFETY: the timeline semaphore lives as long as the device.
        unsafe { self.raw.wait_semaphores(&info, u64::MAX) }?;
        self.destroy_done(serial.max(self.completed()?));
        self.check_validation()
    }

    /// Waits until the GPU is idle and destroys everything retired.
    pub fn wait_idle(&self) -> Result<()> {
        // SAFETY: waiting for idle is always allowed; the queue lock keeps
        // submissions out meanwhile.
        let submitted = lock(&self.submitted);
        unsafe { self.raw.device_wait_idle() }?;
        drop(submitted);
        self.destroy_done(Serial::MAX);
        self.check_validation()
    }

    /// Fills an extension block of the physical device's properties
    /// (acceleration structure, ray-tracing pipeline limits, ...).
    pub fn query_properties<T: vk::ExtendsPhysicalDeviceProperties2 + ?Sized>(&self, block: &mut T) {
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(block);
        // SAFETY: a plain query of this device's physical device.
        unsafe {
            self.instance
                .raw
                .get_physical_device_properties2(self.physical, &mut props2)
        };
    }

    /// The optimal-tiling features of `format`.
    pub fn format_features(&self, format: vk::Format) -> vk::FormatFeatureFlags {
        // SAFETY: a plain query of this device's physical device.
        unsafe {
            self.instance
                .raw
                .get_physical_device_format_properties(self.physical, format)
        }
        .optimal_tiling_features
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: nothing else holds the device (this is the last Arc); after
        // idle no submission runs, so every retired object can go.
        unsafe {
            let _ = self.raw.device_wait_idle();
        }
        self.destroy_done(Serial::MAX);
        // SAFETY: as above; null handles (a failed Device::new) are skipped by Vulkan.
        unsafe {
            self.raw
                .destroy_command_pool(*self.command_pool.get_mut().unwrap_or_else(|p| p.into_inner()), None);
            self.raw.destroy_semaphore(self.timeline, None);
            // gpu-allocator frees its memory blocks here; it must go before the device.
            ManuallyDrop::drop(&mut self.allocator);
        }
        // `raw` (the device) and then `instance` drop after this, in field order.
        let left = std::mem::take(&mut *lock(&self.instance.messages));
        if !left.is_empty() {
            for m in &left {
                log::error!("validation message at shutdown: {m}");
            }
            // Put them back: a test holding the sink reads them after the drop.
            lock(&self.instance.messages).extend(left);
        }
    }
}

/// Creates the logical device with the features cubeflect uses, plus ray
/// tracing when asked (refused with a reason where the device has none).
fn create_logical_device(
    instance: &Instance,
    physical: vk::PhysicalDevice,
    queue_family: u32,
    info: &DeviceInfo,
    options: &DeviceOptions,
) -> Result<LogicalDevice> {
    let (ray_query, rt_pipeline) = (options.ray_query, options.ray_tracing_pipeline);
    if ray_query && !(info.ray_query && info.acceleration_structure) {
        return Err(Error::BadInput(format!(
            "{} has no hardware ray queries (VK_KHR_ray_query, VK_KHR_acceleration_structure); use --backend compute",
            info.name
        )));
    }
    if rt_pipeline && !(info.ray_tracing_pipeline && info.acceleration_structure) {
        return Err(Error::BadInput(format!(
            "{} has no ray-tracing pipeline (VK_KHR_ray_tracing_pipeline, VK_KHR_acceleration_structure); use --backend compute",
            info.name
        )));
    }
    let accelerated = ray_query || rt_pipeline;
    let mut enable11 = vk::PhysicalDeviceVulkan11Features::default().multiview(info.multiview);
    // Timeline semaphores are core in Vulkan 1.2 and required of every 1.2 device.
    let mut enable12 = vk::PhysicalDeviceVulkan12Features::default()
        .shader_output_layer(info.shader_output_layer)
        .timeline_semaphore(true)
        .buffer_device_address(accelerated);
    let priorities = [1.0f32];
    let queue_info = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(queue_family)
        .queue_priorities(&priorities)];
    // Mirrors index their probe and materials their texture with a value that
    // is uniform per draw (it comes from the draw's push constant).
    let core = vk::PhysicalDeviceFeatures::default()
        .shader_sampled_image_array_dynamic_indexing(info.dynamic_indexing)
        .fragment_stores_and_atomics(info.fragment_stores)
        .image_cube_array(info.image_cube_array);
    let mut extensions = Vec::new();
    if accelerated {
        extensions.push(ash::khr::acceleration_structure::NAME.as_ptr());
        extensions.push(ash::khr::deferred_host_operations::NAME.as_ptr());
    }
    if ray_query {
        extensions.push(ash::khr::ray_query::NAME.as_ptr());
    }
    if rt_pipeline {
        extensions.push(ash::khr::ray_tracing_pipeline::NAME.as_ptr());
    }
    if !options.window_extensions.is_empty() {
        // SAFETY: a plain query of the picked physical device.
        let available = unsafe { instance.raw.enumerate_device_extension_properties(physical) }?;
        if !available
            .iter()
            .any(|e| e.extension_name_as_c_str().ok() == Some(ash::khr::swapchain::NAME))
        {
            return Err(Error::NoDevice(format!(
                "{} cannot present to a window (no VK_KHR_swapchain); use `cubeflect render`",
                info.name
            )));
        }
        extensions.push(ash::khr::swapchain::NAME.as_ptr());
    }
    let mut accel_features = vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default().acceleration_structure(true);
    let mut rq_features = vk::PhysicalDeviceRayQueryFeaturesKHR::default().ray_query(true);
    let mut rt_features = vk::PhysicalDeviceRayTracingPipelineFeaturesKHR::default().ray_tracing_pipeline(true);
    let mut device_info = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queue_info)
        .enabled_features(&core)
        .enabled_extension_names(&extensions)
        .push_next(&mut enable11)
        .push_next(&mut enable12);
    if accelerated {
        device_info = device_info.push_next(&mut accel_features);
    }
    if ray_query {
        device_info = device_info.push_next(&mut rq_features);
    }
    if rt_pipeline {
        device_info = device_info.push_next(&mut rt_features);
    }
    // SAFETY: every pointer in the create info outlives the call.
    let raw = unsafe { instance.raw.create_device(physical, &device_info, None) }?;
    Ok(LogicalDevice(raw))
}
