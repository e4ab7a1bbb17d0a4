//! The old home of the context, kept so existing paths resolve: the instance, messenger,
//! adapter choice and device now live in `instance`,
//! [`debug`](super::debug), [`adapter`](super::adapter) and [`device`](super::device).

pub use super::adapter::{list_devices, DeviceInfo};
pub use super::conv::type_name;
pub use super::debug::ValidationReport;
pub(crate) use super::device::Device;
pub use super::device::{Context, ContextOptions};
