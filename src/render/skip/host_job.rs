//! The host's computation of a new iso value's per-cell map (host_map.rs) on a thread of
//! its own: queued at the new iso value, started by the next frame (the first at the iso
//! value keeps every core), collected once finished. A new iso value drops what is queued
//! or running for the last one (a running thread ends unused).

use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::host_map::{host_distance_map, HostMapInput};
use super::range::GpuIsos;

/// The grid a map is computed over.
#[derive(Clone, Copy)]
pub(crate) struct MapGrid {
    pub cell_dims: [u32; 3],
    pub macro_dims: [u32; 3],
    pub macro_size: u32,
    pub cap: u32,
    pub sections: u32,
}

/// What a map is computed from: per brick its candidate bits (`brick_dims` bricks of
/// `brick_size` cells), and each macrocell's distance to an active one.
pub(crate) struct MapInputs {
    pub masks: Vec<u64>,
    pub brick_dims: [u32; 3],
    pub brick_size: u32,
    pub macro_distance: Vec<u32>,
}

/// A map with the wall time its computation took.
type TimedMap = (Vec<u8>, Duration);

/// The host's map computation for the current set of iso values, if any.
#[derive(Default)]
pub(crate) struct HostMaps {
    queued: Option<(GpuIsos, MapGrid, MapInputs)>,
    running: Option<(GpuIsos, JoinHandle<TimedMap>)>,
}

impl HostMaps {
    /// Queues the map of `iso`, dropping any earlier one.
    pub fn queue(&mut self, iso: GpuIsos, grid: MapGrid, inputs: MapInputs) {
        self.running = None;
        self.queued = Some((iso, grid, inputs));
    }

    /// Drops what is queued or running.
    pub fn clear(&mut self) {
        self.queued = None;
        self.running = None;
    }

    /// Whether a map is queued or running (the GPU then builds nothing).
    pub fn busy(&self) -> bool {
        self.queued.is_some() || self.running.is_some()
    }

    /// Starts the queued map where `start` or `wait`, and returns the running one's map
    /// and wall time once its thread has finished (with `wait`, once it does). A thread
    /// that panicked returns nothing: the GPU then builds the map.
    pub fn poll(&mut self, start: bool, wait: bool) -> Option<(GpuIsos, Vec<u8>, Duration)> {
        if start || wait {
            if let Some((iso, grid, inputs)) = self.queued.take() {
                self.running = Some((iso, std::thread::spawn(move || compute(grid, inputs))));
            }
        }
        let (iso, thread) = self.running.take_if(|(_, t)| wait || t.is_finished())?;
        match thread.join() {
            Ok((map, time)) => Some((iso, map, time)),
            Err(_) => {
                log::error!("the host's per-cell distance map failed: the GPU builds it");
                None
            }
        }
    }
}

fn compute(grid: MapGrid, inputs: MapInputs) -> TimedMap {
    let started = Instant::now();
    let map = host_distance_map(&HostMapInput {
        masks: &inputs.masks,
        brick_dims: inputs.brick_dims,
        brick_size: inputs.brick_size,
        cell_dims: grid.cell_dims,
        macro_distance: &inputs.macro_distance,
        macro_dims: grid.macro_dims,
        macro_size: grid.macro_size,
        cap: grid.cap,
        sections: grid.sections,
    });
    (map, started.elapsed())
}
