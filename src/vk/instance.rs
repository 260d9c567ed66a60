//! The Vulkan loader, instance and validation messenger, owned together so that
//! a failure anywhere after `vkCreateInstance` still destroys what was made.

use super::validation;
use crate::error::{Error, Result};
use ash::vk;
use std::ffi::{c_void, CStr, CString};
use std::sync::{Arc, Mutex};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Validation messages not yet reported, shared with whoever wants to read
/// them after the device is gone (the layer reports leaks at vkDestroyDevice).
pub type MessageSink = Arc<Mutex<Vec<String>>>;

pub struct Instance {
    pub entry: ash::Entry,
    pub raw: ash::Instance,
    debug: Option<ash::ext::debug_utils::Instance>,
    messenger: vk::DebugUtilsMessengerEXT,
    /// Whether VK_EXT_debug_utils is on (object names and labels).
    pub debug_utils: bool,
    /// Kept alive until the messenger is destroyed: the callback writes here.
    pub messages: MessageSink,
}

unsafe extern "system" fn on_validation_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data; `user` is the sink that
    // `Instance` keeps alive until after the messenger is destroyed.
    let (id, text) = unsafe {
        let d = &*data;
        let read = |p: *const std::ffi::c_char| {
            if p.is_null() {
                String::new()
            } else {
                CStr::from_ptr(p).to_string_lossy().into_owned()
            }
        };
        (read(d.p_message_id_name), read(d.p_message))
    };
    if let Some(a) = validation::allowed(&id, &text) {
        log::debug!("validation (allowed: {}): {text}", a.reason);
        return vk::FALSE;
    }
    let line = format!("[{severity:?} {types:?}] {text}");
    log::warn!("validation: {line}");
    // SAFETY: as above, `user` points at the Mutex inside the sink's Arc.
    let sink = unsafe { &*(user as *const Mutex<Vec<String>>) };
    if let Ok(mut v) = sink.lock() {
        v.push(line);
    }
    vk::FALSE
}

fn messenger_info<'a>(user: *mut c_void) -> vk::DebugUtilsMessengerCreateInfoEXT<'a> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR)
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_validation_message))
        .user_data(user)
}

impl Instance {
    /// A Vulkan 1.3 instance, with the validation layer when `validation`
    /// (hazard tracking and best practices too, unless `core_checks_only`) and
    /// the instance extensions in `window` (a window system's surface ones).
    pub fn new(validation: bool, core_checks_only: bool, window: &[&CStr]) -> Result<Instance> {
        let features = validation && !core_checks_only;
        // SAFETY: loading libvulkan runs its initialisers; nothing else is in flight.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| {
            Error::NoDevice(format!(
                "cannot load the Vulkan loader ({e}); on Debian install libvulkan1 and mesa-vulkan-drivers (scripts/setup.sh does)"
            ))
        })?;
        let messages: MessageSink = Arc::new(Mutex::new(Vec::new()));
        // SAFETY: plain queries on a loaded entry.
        let layers = unsafe { entry.enumerate_instance_layer_properties() }?;
        let has_layer = layers
            .iter()
            .any(|l| l.layer_name_as_c_str().ok() == Some(VALIDATION_LAYER));
        if validation && !has_layer {
            return Err(Error::NoDevice(
                "validation was asked for but VK_LAYER_KHRONOS_validation is not installed; on Debian install vulkan-validationlayers".into(),
            ));
        }
        // SAFETY: as above.
        let extensions = unsafe { entry.enumerate_instance_extension_properties(None) }?;
        let debug_utils = validation
            || extensions
                .iter()
                .any(|e| e.extension_name_as_c_str().ok() == Some(ash::ext::debug_utils::NAME));
        let layer_names: Vec<*const i8> = if validation {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            Vec::new()
        };
        let mut ext_names: Vec<*const i8> = if debug_utils {
            vec![ash::ext::debug_utils::NAME.as_ptr()]
        } else {
            Vec::new()
        };
        if let Some(missing) = window
            .iter()
            .find(|w| !extensions.iter().any(|e| e.extension_name_as_c_str().ok() == Some(**w)))
        {
            return Err(Error::NoDevice(format!(
                "the Vulkan loader has no {} (needed to show a window); on Debian install mesa-vulkan-drivers (scripts/setup.sh does)",
                missing.to_string_lossy()
            )));
        }
        ext_names.extend(window.iter().map(|w| w.as_ptr()));
        // Hazard tracking and best practices are asked for through
        // VK_EXT_validation_features, which the layer itself provides.
        if features {
            // SAFETY: a plain query of the layer, which is installed (checked above).
            let layer_extensions = unsafe { entry.enumerate_instance_extension_properties(Some(VALIDATION_LAYER)) }?;
            if !layer_extensions
                .iter()
                .any(|e| e.extension_name_as_c_str().ok() == Some(ash::ext::validation_features::NAME))
            {
                return Err(Error::NoDevice(
                    "the validation layer has no VK_EXT_validation_features, so it cannot track hazards; install vulkan-validationlayers 1.3.239 or later".into(),
                ));
            }
            ext_names.push(ash::ext::validation_features::NAME.as_ptr());
        }
        let app_name = CString::new("cubeflect").expect("no NUL in a literal");
        let app = vk::ApplicationInfo::default()
            .application_name(&app_name)
            .engine_name(&app_name)
            .api_version(vk::API_VERSION_1_3);
        let user = Arc::as_ptr(&messages).cast_mut().cast::<c_void>();
        let mut during_create = messenger_info(user);
        let mut enabled =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&validation::ENABLED_FEATURES);
        let mut instance_info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_names)
            .enabled_extension_names(&ext_names);
        if validation {
            // Also catches what the layer says while the instance is created and destroyed.
            instance_info = instance_info.push_next(&mut during_create);
        }
        if features {
            instance_info = instance_info.push_next(&mut enabled);
        }
        // SAFETY: every pointer in the create info outlives the call.
        let raw = unsafe { entry.create_instance(&instance_info, None) }.map_err(|e| {
            Error::NoDevice(format!(
                "vkCreateInstance failed ({e}); is a Vulkan driver installed? On Debian: mesa-vulkan-drivers (scripts/setup.sh)"
            ))
        })?;
        let debug = debug_utils.then(|| ash::ext::debug_utils::Instance::new(&entry, &raw));
        // Owned from here on: an early return below destroys the instance.
        let mut instance = Instance {
            entry,
            raw,
            debug,
            messenger: vk::DebugUtilsMessengerEXT::null(),
            debug_utils,
            messages,
        };
        if let (Some(d), true) = (&instance.debug, validation) {
            // SAFETY: the sink the callback writes to lives as long as `instance`.
            instance.messenger = unsafe { d.create_debug_utils_messenger(&messenger_info(user), None) }?;
        }
        Ok(instance)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the device made from this instance is gone (Device drops its
        // logical device before its Instance); nothing else uses these handles.
        unsafe {
            if let Some(d) = &self.debug {
                if self.messenger != vk::DebugUtilsMessengerEXT::null() {
                    d.destroy_debug_utils_messenger(self.messenger, None);
                }
            }
            self.raw.destroy_instance(None);
        }
    }
}
