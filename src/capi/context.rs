//! Contexts: isocast's own headless device, or a host's instance, device and queue.

use std::ffi::{c_char, CStr, CString};

use ash::vk::{self, Handle};

use super::status::{check_size, deref, deref_mut, guard, Failure};
use super::types::IsocastHostHandles;
use crate::vk::{Context, ContextOptions, HostFeatures, HostHandles};

/// A Vulkan context: a device and queue isocast renders on.
pub struct IsocastContext {
    pub(crate) ctx: Context,
    /// The device's name as a C string, for `isocast_context_device_name`.
    name: CString,
}

impl IsocastContext {
    fn boxed(ctx: Context) -> *mut Self {
        let name = CString::new(ctx.info().name.replace('\0', "")).unwrap_or_default();
        Box::into_raw(Box::new(Self { ctx, name }))
    }
}

/// Creates a context on a device of isocast's own (headless, no window system).
/// `device_name`: NULL for the best device, else a substring of the device's name (as
/// `isocast devices` lists them). `validation`: 1 to enable the Khronos validation layer
/// (synchronization validation included), 0 not to. Thread-safe.
///
/// # Safety
/// `device_name` is NULL or a NUL-terminated string; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_context_create(
    device_name: *const c_char,
    validation: u32,
    out: *mut *mut IsocastContext,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let out = unsafe { deref_mut(out, "out") }?;
        *out = std::ptr::null_mut();
        let device = if device_name.is_null() {
            None
        } else {
            // SAFETY: a NUL-terminated string (the caller's contract).
            let name = unsafe { CStr::from_ptr(device_name) };
            Some(
                name.to_str()
                    .map_err(|_| Failure::invalid("device_name is not UTF-8"))?
                    .to_owned(),
            )
        };
        let validation = match validation {
            0 => false,
            1 => true,
            v => {
                return Err(Failure::invalid(format!(
                    "validation is {v}, must be 0 or 1"
                )))
            }
        };
        let ctx = Context::new(&ContextOptions { validation, device })?;
        *out = IsocastContext::boxed(ctx);
        Ok(())
    })
}

/// Wraps a host's own Vulkan objects (isocast destroys none of them): the instance
/// (Vulkan 1.2 or later), its physical device, a device made on it with the
/// `timelineSemaphore` feature enabled, and a queue with compute. isocast loads the
/// Vulkan functions from the process's loader (`libvulkan.so.1`). Thread-safe.
///
/// # Safety
/// `handles` is NULL or valid; its objects are valid, belong together and outlive the
/// context and everything made from it; the host synchronizes its own use of the queue
/// with isocast's calls that submit (see the README's list); `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_context_from_raw(
    handles: *const IsocastHostHandles,
    out: *mut *mut IsocastContext,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let out = unsafe { deref_mut(out, "out") }?;
        *out = std::ptr::null_mut();
        // SAFETY: the caller's contract.
        let h = unsafe { deref(handles, "handles") }?;
        check_size(
            "IsocastHostHandles",
            h.struct_size,
            std::mem::size_of::<IsocastHostHandles>(),
        )?;
        if h.instance.is_null() || h.physical_device.is_null() || h.device.is_null() {
            return Err(Failure::null("a handle in IsocastHostHandles"));
        }
        // SAFETY: loading the system's Vulkan loader runs its initialisation only.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| {
            Failure::new(
                super::ISOCAST_ERROR_DEVICE,
                format!("loading the Vulkan loader: {e}"),
            )
        })?;
        let raw_instance = vk::Instance::from_raw(h.instance as u64);
        // SAFETY: a valid instance of this loader (the caller's contract).
        let instance = unsafe { ash::Instance::load(entry.static_fn(), raw_instance) };
        let raw_device = vk::Device::from_raw(h.device as u64);
        // SAFETY: a valid device of this instance (the caller's contract).
        let device = unsafe { ash::Device::load(instance.fp_v1_0(), raw_device) };
        let handles = HostHandles {
            entry,
            instance,
            physical: vk::PhysicalDevice::from_raw(h.physical_device as u64),
            device,
            queue_family: h.queue_family,
            queue_index: h.queue_index,
        };
        let features = HostFeatures::default()
            .buffer_device_address(h.buffer_device_address == 1)
            .timeline_semaphore(true);
        // SAFETY: the caller's contract is from_raw's.
        let ctx = unsafe { Context::from_raw(handles, features) }?;
        *out = IsocastContext::boxed(ctx);
        Ok(())
    })
}

/// The device's name (valid while the context lives), or NULL for a NULL context.
///
/// # Safety
/// `ctx` is NULL or a live context.
#[no_mangle]
pub unsafe extern "C" fn isocast_context_device_name(ctx: *const IsocastContext) -> *const c_char {
    // SAFETY: the caller's contract.
    match unsafe { ctx.as_ref() } {
        Some(ctx) => ctx.name.as_ptr(),
        None => std::ptr::null(),
    }
}

/// Destroys a context (NULL: nothing). Renderers and compositors made from it keep its
/// device alive until they are destroyed too.
///
/// # Safety
/// `ctx` is NULL or a context from this library, not used again.
#[no_mangle]
pub unsafe extern "C" fn isocast_context_destroy(ctx: *mut IsocastContext) {
    if !ctx.is_null() {
        let _ = guard(|| {
            // SAFETY: made by Box::into_raw here, destroyed once (the caller's contract).
            drop(unsafe { Box::from_raw(ctx) });
            Ok(())
        });
    }
}

/// How many validation-layer errors and warnings the context's device has reported so
/// far (the first message is `isocast_last_error()`'s text after this call when there
/// are any). `ISOCAST_ERROR_INVALID_ARGUMENT` when the context was made without
/// validation (a host's own device reports to the host's messenger).
///
/// # Safety
/// `ctx` is NULL or live; `count` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_context_validation_count(
    ctx: *const IsocastContext,
    count: *mut u64,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let ctx = &unsafe { deref(ctx, "ctx") }?.ctx;
        // SAFETY: the caller's contract.
        let count = unsafe { deref_mut(count, "count") }?;
        let report = ctx
            .validation()
            .ok_or_else(|| Failure::invalid("the context was created without validation"))?;
        let messages = report.messages();
        *count = messages.len() as u64;
        match messages.first() {
            Some(first) => Err(Failure::new(super::ISOCAST_OK, first.clone())),
            None => Ok(()),
        }
    })
}
