//! `VK_EXT_debug_utils`: the validation messenger and its message counts, and the names
//! every isocast object carries so that validation messages and capture tools say which
//! buffer or image they mean.
//!
//! It does not decide whether validation is on or which layers load (that is
//! `instance`); it only listens and names.

use std::ffi::{c_void, CStr, CString};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use ash::vk;

use super::conv;
use crate::error::{Result, VkContext};

/// Errors and warnings reported by the validation layer since the context was made.
#[derive(Debug, Default)]
pub struct ValidationReport {
    errors: AtomicU32,
    warnings: AtomicU32,
    messages: Mutex<Vec<String>>,
}

impl ValidationReport {
    /// Number of validation errors so far.
    pub fn errors(&self) -> u32 {
        self.errors.load(Ordering::SeqCst)
    }
    /// Number of validation warnings so far.
    pub fn warnings(&self) -> u32 {
        self.warnings.load(Ordering::SeqCst)
    }
    /// The text of every error and warning, in order.
    pub fn messages(&self) -> Vec<String> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }

    /// Counts (and logs) one message of `severity`; info and verbose messages are ignored.
    fn record(&self, severity: vk::DebugUtilsMessageSeverityFlagsEXT, message: String) {
        if !conv::is_counted(severity) {
            return;
        }
        if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
            self.errors.fetch_add(1, Ordering::SeqCst);
            log::error!("validation: {message}");
        } else {
            self.warnings.fetch_add(1, Ordering::SeqCst);
            log::warn!("validation: {message}");
        }
        if let Ok(mut messages) = self.messages.lock() {
            messages.push(message);
        }
    }
}

/// The messenger callback: `user` is the address of a [`ValidationReport`].
unsafe extern "system" fn on_validation_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes null or valid callback data for the duration of the call.
    let data = unsafe { data.as_ref() };
    let message = data
        .filter(|d| !d.p_message.is_null())
        // SAFETY: a non-null `pMessage` is a NUL-terminated string (Vulkan spec).
        .map(|d| unsafe { CStr::from_ptr(d.p_message) })
        .map(|m| m.to_string_lossy().into_owned())
        .unwrap_or_default();
    // SAFETY: `user` is `Arc::as_ptr` of the report the instance keeps alive until after
    // both the messenger and the instance are destroyed (see `messenger_info`).
    if let Some(report) = unsafe { (user as *const ValidationReport).as_ref() } {
        report.record(severity, message);
    }
    vk::FALSE
}

/// The create info of a messenger that counts errors and warnings of every message type
/// into `report`. Chained into `VkInstanceCreateInfo` it also hears instance creation and
/// destruction.
///
/// The info holds `report`'s address: the caller keeps `report` alive for as long as
/// a messenger (or instance) made from it exists.
pub(crate) fn messenger_info(
    report: &Arc<ValidationReport>,
) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_validation_message))
        .user_data(Arc::as_ptr(report) as *mut c_void)
}

/// A debug messenger with the report it counts into. Destroy it (drop it) before its
/// instance: `Instance` (instance.rs) does so in its `Drop`.
pub(crate) struct Messenger {
    loader: ash::ext::debug_utils::Instance,
    raw: vk::DebugUtilsMessengerEXT,
    /// Kept alive here because the messenger holds its address.
    _report: Arc<ValidationReport>,
}

impl Messenger {
    /// Creates a messenger counting into `report` on the instance `loader` was made for.
    pub fn new(
        loader: &ash::ext::debug_utils::Instance,
        report: &Arc<ValidationReport>,
    ) -> Result<Self> {
        let info = messenger_info(report);
        // SAFETY: the info is valid; its user data (the report) lives in `Self` beside the
        // messenger, which `Drop` destroys.
        let raw = unsafe { loader.create_debug_utils_messenger(&info, None) }
            .context(|| "creating the debug messenger".into())?;
        Ok(Self {
            loader: loader.clone(),
            raw,
            _report: report.clone(),
        })
    }
}

impl Drop for Messenger {
    fn drop(&mut self) {
        // SAFETY: the messenger belongs to the loader's instance, which is still alive (the
        // instance drops its messenger first), and it is destroyed exactly once.
        unsafe { self.loader.destroy_debug_utils_messenger(self.raw, None) };
    }
}

/// Object naming through `vkSetDebugUtilsObjectNameEXT`, for one device.
#[derive(Clone)]
pub(crate) struct ObjectNames {
    loader: ash::ext::debug_utils::Device,
}

impl ObjectNames {
    /// Loads the naming entry point for `device`; the instance must have
    /// `VK_EXT_debug_utils` enabled.
    pub fn new(instance: &ash::Instance, device: &ash::Device) -> Self {
        Self {
            loader: ash::ext::debug_utils::Device::new(instance, device),
        }
    }

    /// Names `handle` (an object of this device). A failure is logged, never returned:
    /// a name is a diagnostic aid.
    pub fn set<H: vk::Handle>(&self, handle: H, name: &str) {
        // A name with an interior NUL is cut there rather than dropped.
        let name = CString::new(name.split('\0').next().unwrap_or_default()).unwrap_or_default();
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        // SAFETY: `handle` is a live object of the loader's device (the caller's contract:
        // every caller names an object it just created), and `info` outlives the call.
        if let Err(e) = unsafe { self.loader.set_debug_utils_object_name(&info) } {
            log::warn!("naming {name:?}: {e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use ash::vk;
    use gpu_allocator::MemoryLocation;

    use super::ValidationReport;
    use crate::vk::buffer::{record_copy, Buffer};
    use crate::vk::commands::{Commands, DEFAULT_TIMEOUT};
    use crate::vk::{Context, ContextOptions};
    use crate::Error;

    #[test]
    fn errors_and_warnings_count_info_does_not() {
        let report = ValidationReport::default();
        report.record(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR, "e".into());
        report.record(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING, "w".into());
        report.record(vk::DebugUtilsMessageSeverityFlagsEXT::INFO, "i".into());
        assert_eq!((report.errors(), report.warnings()), (1, 1));
        assert_eq!(report.messages(), ["e", "w"]);
    }

    /// Synchronization validation is on, and messages name the objects: two copies into
    /// one buffer without a barrier between them are a write-after-write hazard.
    #[test]
    fn an_unsynchronized_write_is_reported_with_the_buffer_name() {
        let options = ContextOptions {
            validation: true,
            device: std::env::var("ISOCAST_DEVICE").ok(),
        };
        let ctx = match Context::new(&options) {
            Err(Error::NoValidationLayer) => {
                eprintln!("skipped: the validation layer is not installed");
                return;
            }
            other => other.expect("a Vulkan device"),
        };
        let report = ctx.validation().expect("validation is on");
        {
            let device = &ctx.device;
            let usage = vk::BufferUsageFlags::TRANSFER_SRC;
            let src = Buffer::new(
                device,
                "hazard source",
                256,
                usage,
                MemoryLocation::CpuToGpu,
            )
            .unwrap();
            let usage = vk::BufferUsageFlags::TRANSFER_DST;
            let dst =
                Buffer::new(device, "hazard target", 256, usage, MemoryLocation::GpuOnly).unwrap();
            let mut commands = Commands::named(device, "hazard commands").unwrap();
            let cmd = commands.begin().unwrap();
            record_copy(device, cmd, &src, &dst, 256);
            record_copy(device, cmd, &src, &dst, 256);
            commands.submit_and_wait(DEFAULT_TIMEOUT).unwrap();
        }
        drop(ctx);
        let messages = report.messages();
        let hazard = messages
            .iter()
            .find(|m| m.contains("SYNC-HAZARD-WRITE-AFTER-WRITE"));
        let hazard = hazard.unwrap_or_else(|| panic!("no hazard reported: {messages:?}"));
        assert!(report.errors() >= 1);
        assert!(hazard.contains("hazard target"), "unnamed: {hazard}");
        assert!(
            messages.iter().all(|m| m.contains("SYNC-HAZARD")),
            "{messages:?}"
        );
    }
}
