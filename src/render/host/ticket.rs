//! Frame tickets: each frame a host records isocast's commands into takes one, and its
//! submission signals the ticket's value on the renderer's timeline semaphore. A record
//! slot (and a compositor pass's descriptor set) is rewritten only once the frame that
//! last used it has signalled, so frames in flight are kept safe by the renderer itself,
//! not by a count the host promises to respect.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;

use crate::error::{invalid, Error, Result};
use crate::vk::device::Device;
use crate::vk::timeline::Timeline;
use crate::vk::DEFAULT_TIMEOUT;

/// How many frames with [`Renderer::record`](crate::render::Renderer::record)ed commands may
/// be pending at once without waiting: each of that many consecutive
/// [`FrameTicket`]s has its own descriptor set, uniform buffer, skip-level staging and
/// timer. With more in flight, [`Renderer::begin_frame`](crate::render::Renderer::begin_frame)
/// waits for the oldest to signal.
pub const RECORD_SLOTS: usize = 3;

/// One frame's place on a renderer's timeline, from
/// [`Renderer::begin_frame`](crate::render::Renderer::begin_frame). Pass it to every
/// `record*` call of that frame (the renderer's and the
/// [`DepthCompositor`](crate::render::DepthCompositor)'s), and signal it from the
/// submission of the command buffers they were recorded into: add
/// [`signal_info`](Self::signal_info) to `vkQueueSubmit2`'s signal list (or
/// [`semaphore`](Self::semaphore) with [`value`](Self::value) through
/// `VkTimelineSemaphoreSubmitInfo`). A frame whose ticket is never signalled makes the
/// renderer's next use of its slot fail with
/// [`Error::FrameNotSignalled`] after the timeout.
#[must_use = "a frame's ticket is passed to its record calls and signalled by its submission"]
pub struct FrameTicket {
    /// Shared so that a compositor that recorded with the ticket can wait for the frame
    /// when it drops, whichever of it and the renderer goes first.
    timeline: Arc<Timeline>,
    value: u64,
}

impl std::fmt::Debug for FrameTicket {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameTicket")
            .field("semaphore", &self.timeline.handle())
            .field("value", &self.value)
            .finish()
    }
}

impl FrameTicket {
    /// The renderer's timeline semaphore.
    pub fn semaphore(&self) -> vk::Semaphore {
        self.timeline.handle()
    }

    /// The value the frame's submission signals (increasing by one per ticket).
    pub fn value(&self) -> u64 {
        self.value
    }

    /// The signal operation for `vkQueueSubmit2` (after all commands).
    pub fn signal_info(&self) -> vk::SemaphoreSubmitInfo<'static> {
        vk::SemaphoreSubmitInfo::default()
            .semaphore(self.timeline.handle())
            .value(self.value)
            .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
    }

    /// The record slot (and compositor set) this frame owns.
    pub(crate) fn slot(&self) -> usize {
        ((self.value - 1) % RECORD_SLOTS as u64) as usize
    }
}

/// Per slot, the frame (its timeline and ticket value) that last recorded into it: what
/// both owners of per-slot state (the renderer's record slots, each compositor pass's
/// descriptor sets) consult before rewriting a slot.
#[derive(Default)]
pub(crate) struct SlotUse {
    frames: [Option<(Arc<Timeline>, u64)>; RECORD_SLOTS],
}

impl SlotUse {
    /// Refuses a ticket whose slot already holds its frame or a later one of the same
    /// timeline (recorded twice in a frame, or a stale ticket).
    pub fn check(&self, ticket: &FrameTicket, what: &'static str) -> Result<()> {
        match &self.frames[ticket.slot()] {
            Some((timeline, value))
                if Arc::ptr_eq(timeline, &ticket.timeline) && *value >= ticket.value =>
            {
                Err(invalid(
                    what,
                    format!(
                        "frame ticket {} was already recorded into (or a later one was): once per frame, a new ticket per frame",
                        ticket.value
                    ),
                ))
            }
            _ => Ok(()),
        }
    }

    /// The ticket takes its slot, once checked and once the slot's previous frame has
    /// signalled.
    pub fn take(
        &mut self,
        ticket: &FrameTicket,
        what: &'static str,
        timeout: Duration,
    ) -> Result<()> {
        self.check(ticket, what)?;
        self.wait(ticket.slot(), timeout)?;
        self.frames[ticket.slot()] = Some((ticket.timeline.clone(), ticket.value));
        Ok(())
    }

    /// Waits until the frame that last used `slot` has signalled (at once for none).
    pub fn wait(&self, slot: usize, timeout: Duration) -> Result<()> {
        match &self.frames[slot] {
            Some((timeline, value)) => signalled(timeline.wait(*value, timeout), *value),
            None => Ok(()),
        }
    }

    /// Waits for every frame recorded into any slot.
    pub fn wait_all(&self, timeout: Duration) -> Result<()> {
        (0..RECORD_SLOTS).try_for_each(|slot| self.wait(slot, timeout))
    }

    /// The ticket value of the frame that last used `slot` (0: none).
    pub fn value(&self, slot: usize) -> u64 {
        self.frames[slot].as_ref().map_or(0, |(_, value)| *value)
    }

    /// The newest ticket value recorded into any slot.
    pub fn newest(&self) -> u64 {
        (0..RECORD_SLOTS)
            .map(|slot| self.value(slot))
            .max()
            .unwrap_or(0)
    }
}

/// A renderer's timeline: the tickets it has handed out, and waits for their frames.
pub(crate) struct FrameClock {
    timeline: Arc<Timeline>,
    issued: u64,
    timeout: Duration,
}

impl FrameClock {
    pub fn new(device: &Arc<Device>) -> Result<Self> {
        Ok(Self {
            timeline: Arc::new(Timeline::new(device, "isocast recorded frames")?),
            issued: 0,
            timeout: DEFAULT_TIMEOUT,
        })
    }

    /// The next frame's ticket, once the frame that used its slot `RECORD_SLOTS` tickets
    /// earlier has signalled (with at most `RECORD_SLOTS` − 1 frames in flight, at once).
    pub fn begin(&mut self, slots: &SlotUse) -> Result<FrameTicket> {
        let ticket = FrameTicket {
            timeline: self.timeline.clone(),
            value: self.issued + 1,
        };
        slots.wait(ticket.slot(), self.timeout)?;
        self.issued = ticket.value;
        Ok(ticket)
    }

    /// Refuses a ticket from another renderer, or one older than the newest handed out.
    pub fn check(&self, ticket: &FrameTicket) -> Result<()> {
        if !Arc::ptr_eq(&ticket.timeline, &self.timeline) || ticket.value != self.issued {
            return Err(invalid(
                "frame ticket",
                format!(
                    "ticket {} is not this renderer's newest ({}): take one with begin_frame for each frame",
                    ticket.value, self.issued
                ),
            ));
        }
        Ok(())
    }

    pub fn set_timeout(&mut self, timeout: Duration) {
        self.timeout = timeout;
    }

    /// Waits until the frame of ticket `value` has signalled (at once for 0).
    pub fn wait_for(&self, value: u64) -> Result<()> {
        signalled(self.timeline.wait(value, self.timeout), value)
    }

    pub fn timeout(&self) -> Duration {
        self.timeout
    }
}

fn signalled(waited: Result<()>, value: u64) -> Result<()> {
    waited.map_err(|e| match e {
        Error::Timeout(timeout) => Error::FrameNotSignalled { value, timeout },
        e => e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Context, ContextOptions};

    /// Signals `value` on `ticket`'s timeline from the host, as a submission would.
    fn signal(device: &Device, ticket: &FrameTicket) {
        let info = vk::SemaphoreSignalInfo::default()
            .semaphore(ticket.semaphore())
            .value(ticket.value());
        // SAFETY: a timeline semaphore of this device, signalled with a larger value.
        unsafe { device.raw.signal_semaphore(&info) }.unwrap();
    }

    /// A slot is reused only once its frame signalled: with three frames recorded and
    /// none signalled, the fourth ticket fails (in the timeout) instead of handing out
    /// slot 0; once frame 1 signals it is handed out at once. A ticket records once, and
    /// only the newest is taken.
    #[test]
    fn a_slot_is_handed_out_again_only_after_its_frame_signalled() {
        let options = ContextOptions {
            validation: true,
            device: std::env::var("ISOCAST_DEVICE").ok(),
        };
        let ctx = Context::new(&options).expect("a Vulkan device with the validation layer");
        let report = ctx.validation().expect("validation is on");
        {
            let device = &ctx.device;
            let mut clock = FrameClock::new(device).unwrap();
            clock.set_timeout(Duration::from_millis(50));
            let mut slots = SlotUse::default();
            let mut tickets = Vec::new();
            for _ in 0..RECORD_SLOTS {
                let ticket = clock.begin(&slots).unwrap();
                clock.check(&ticket).unwrap();
                let timeout = Duration::from_millis(50);
                slots.take(&ticket, "test", timeout).unwrap();
                assert!(
                    slots.take(&ticket, "test", timeout).is_err(),
                    "recorded twice"
                );
                tickets.push(ticket);
            }
            assert!(clock.check(&tickets[0]).is_err(), "a stale ticket");
            match clock.begin(&slots) {
                Err(Error::FrameNotSignalled { value: 1, .. }) => {}
                other => panic!("expected frame 1 not signalled, got {other:?}"),
            }
            signal(device, &tickets[0]);
            let fourth = clock.begin(&slots).unwrap();
            assert_eq!((fourth.value(), fourth.slot()), (4, 0));
            for ticket in &tickets[1..] {
                signal(device, ticket);
            }
            slots.wait_all(Duration::from_millis(50)).unwrap();
        }
        drop(ctx);
        let messages = report.messages();
        assert!(messages.is_empty(), "validation: {}", messages.join("\n"));
    }
}
