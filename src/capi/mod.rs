//! The C API (feature `capi`): isocast for C and C++ hosts, over the same embedding API
//! Rust hosts use. `include/isocast.h` is generated from these declarations by build.rs
//! (cbindgen) and checked against the committed copy by `tests/capi.rs`.
//!
//! Conventions every entry point keeps:
//! - It returns an `ISOCAST_*` status (`ISOCAST_OK` = 0); on failure
//!   `isocast_last_error()` holds a one-line message for the calling thread.
//! - No panic crosses the boundary: one is caught and returned as `ISOCAST_ERROR_PANIC`.
//! - Null pointers, wrong `struct_size`s and out-of-range values are refused with a
//!   status, never dereferenced.
//! - Handles (`IsocastContext`, `IsocastVolume`, `IsocastRenderer`, `IsocastCompositor`)
//!   are destroyed by one call each, in any order (a renderer keeps its context's device
//!   alive); destroying NULL does nothing.
//! - Threads: a context may be used from several threads at once; a renderer, a volume
//!   or a compositor by one thread at a time (it may move between threads).
//!
//! The rooms: `status.rs` (codes, last error, the panic guard), `types.rs` (the plain
//! structs and their conversions), `context.rs`, `volume.rs`, `renderer.rs` (render, pick,
//! record), `compositor.rs` (depth compositing with the host's geometry).

mod compositor;
mod context;
mod renderer;
mod status;
mod types;
mod volume;

pub use compositor::*;
pub use context::*;
pub use renderer::*;
pub use status::*;
pub use types::*;
pub use volume::*;

/// `include/isocast.h` as build.rs generated it from this module (for the test that
/// keeps the committed header in step).
pub const GENERATED_HEADER: &str = include_str!(concat!(env!("OUT_DIR"), "/isocast.h"));
