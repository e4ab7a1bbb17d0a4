//! The Vulkan loader and an instance isocast creates: which layers and instance
//! extensions it enables, and its teardown (messenger first, then the instance).
//!
//! - `VK_EXT_debug_utils` is enabled whenever the loader (or the validation layer) offers
//!   it, so objects carry names in any capture tool; with validation it is required.
//! - With validation, the Khronos layer is enabled with synchronization validation through
//!   `VK_EXT_validation_features` (what the layer of Debian 12, 1.3.239, supports; newer
//!   layers accept it too), and a messenger counts every error and warning.
//!
//! It picks no physical device (that is adapter.rs) and enables no
//! surface or present extension: isocast only computes.

use std::ffi::CStr;
use std::sync::Arc;

use ash::vk;

use super::debug::{self, Messenger, ValidationReport};
use crate::error::{Error, Result, VkContext};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// The Vulkan version isocast asks for and needs.
pub(crate) const API_VERSION: u32 = vk::API_VERSION_1_2;

/// Loads the system's Vulkan loader.
pub(crate) fn load_entry() -> Result<ash::Entry> {
    // SAFETY: loading the system loader library runs its initialisers; a library of that
    // name is a genuine Vulkan loader (or fails to load).
    unsafe { ash::Entry::load() }.map_err(|e| Error::NoLoader(e.to_string()))
}

/// An instance isocast created, with its optional validation messenger. Destroyed in
/// `Drop` after its messenger; every device made from it holds it (through an `Arc`)
/// and is destroyed first.
pub(crate) struct Instance {
    /// The loader the instance was created with.
    pub entry: ash::Entry,
    /// The instance.
    pub raw: ash::Instance,
    /// True if `VK_EXT_debug_utils` is enabled: objects can be named.
    pub debug_utils: bool,
    /// The validation messenger, when validation is on.
    messenger: Option<Messenger>,
    /// The report the messenger chained at instance creation counts into (it hears
    /// `vkCreateInstance` and `vkDestroyInstance`); kept until after the instance is gone.
    report: Option<Arc<ValidationReport>>,
}

/// Names of the instance extensions the loader and implicit layers offer, or `layer` does.
fn extension_names(entry: &ash::Entry, layer: Option<&CStr>) -> Result<Vec<String>> {
    // SAFETY: enumerating extensions has no preconditions; `layer` is NUL-terminated.
    let list = unsafe { entry.enumerate_instance_extension_properties(layer) }
        .context(|| "listing Vulkan instance extensions".into())?;
    Ok(list
        .iter()
        .filter_map(|e| e.extension_name_as_c_str().ok())
        .map(|n| n.to_string_lossy().into_owned())
        .collect())
}

fn has_layer(entry: &ash::Entry, name: &CStr) -> Result<bool> {
    // SAFETY: enumerating layers has no preconditions.
    let layers = unsafe { entry.enumerate_instance_layer_properties() }
        .context(|| "listing Vulkan layers".into())?;
    Ok(layers.iter().any(|l| l.layer_name_as_c_str() == Ok(name)))
}

impl Instance {
    /// Creates an instance for Vulkan 1.2; `validation` enables the Khronos layer with
    /// synchronization validation and counts its messages (an error if the layer is not
    /// installed).
    pub fn new(validation: bool) -> Result<Self> {
        let entry = load_entry()?;
        if validation && !has_layer(&entry, VALIDATION_LAYER)? {
            return Err(Error::NoValidationLayer);
        }
        let mut available = extension_names(&entry, None)?;
        if validation {
            available.extend(extension_names(&entry, Some(VALIDATION_LAYER))?);
        }
        let offered = |name: &CStr| available.iter().any(|a| a.as_bytes() == name.to_bytes());
        let debug_utils = offered(ash::ext::debug_utils::NAME);
        if validation && !debug_utils {
            return Err(Error::MissingFeature {
                device: "the Vulkan loader".into(),
                what: "VK_EXT_debug_utils, needed to count validation messages".into(),
            });
        }
        let validation_features = validation && offered(ash::ext::validation_features::NAME);
        if validation && !validation_features {
            log::warn!("the validation layer lacks VK_EXT_validation_features: synchronization validation is off");
        }

        let layers: Vec<*const std::ffi::c_char> = if validation {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            Vec::new()
        };
        let mut extensions = Vec::new();
        if debug_utils {
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        if validation_features {
            extensions.push(ash::ext::validation_features::NAME.as_ptr());
        }
        let app = vk::ApplicationInfo::default()
            .application_name(c"isocast")
            .engine_name(c"isocast")
            .api_version(API_VERSION);
        let report = validation.then(|| Arc::new(ValidationReport::default()));
        let mut messenger_info = report.as_ref().map(debug::messenger_info);
        let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
        let mut create = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        if let Some(info) = messenger_info.as_mut() {
            create = create.push_next(info);
        }
        if validation_features {
            create = create.push_next(&mut features);
        }
        // SAFETY: every pointer in the create info and its chain points at data alive for
        // the call; the chained messenger's report is kept in `Self` past the instance.
        let raw = unsafe { entry.create_instance(&create, None) }
            .context(|| "creating a Vulkan instance".into())?;
        let mut instance = Self {
            entry,
            raw,
            debug_utils,
            messenger: None,
            report,
        };
        // From here on a failure drops `instance`, which destroys what was made.
        if let Some(report) = instance.report.clone() {
            let loader = ash::ext::debug_utils::Instance::new(&instance.entry, &instance.raw);
            instance.messenger = Some(Messenger::new(&loader, &report)?);
        }
        Ok(instance)
    }

    /// The validation report, when validation is on.
    pub fn report(&self) -> Option<&Arc<ValidationReport>> {
        self.report.as_ref()
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // The messenger is a child of the instance: destroy it first.
        drop(self.messenger.take());
        // SAFETY: every device made from this instance holds it through an `Arc` and is
        // destroyed before it; the messenger, its only other child, is gone.
        unsafe { self.raw.destroy_instance(None) };
        // Only now may the report chained at creation go (it heard the destruction).
        drop(self.report.take());
    }
}
