//! The embedding path: a host application records isocast's ray cast into its own
//! command buffers (record.rs: one slot per frame in flight, each owning what the host
//! writes for it) and composites it with its own geometry by depth (depth.rs); each
//! frame's ticket on the renderer's timeline says when its slot may be reused
//! (ticket.rs).

pub mod depth;
pub mod record;
pub mod ticket;

pub use depth::{DepthCompositor, HostProjection};
pub use record::HostTarget;
pub use ticket::{FrameTicket, RECORD_SLOTS};
