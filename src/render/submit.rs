//! The renderer's own queue work: one command buffer, its fence, a GPU timer and the
//! timeout every wait uses.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;

use crate::error::Result;
use crate::render::skip::LevelStaging;
use crate::vk::commands::{Commands, DEFAULT_TIMEOUT};
use crate::vk::device::Device;
use crate::vk::timer::GpuTimer;

/// Records, submits and waits for the renderer's own command buffers.
pub(crate) struct Submitter {
    commands: Commands,
    timer: Option<GpuTimer>,
    /// Where this submitter's frames stage a new iso value's skip levels (rewritten only
    /// when no submission is pending: every submission is waited for).
    staging: LevelStaging,
    /// How long a submission may take before it becomes `Error::Timeout`.
    pub timeout: Duration,
}

impl Submitter {
    /// Without timestamps (`GpuTimer::new` fails), work carries no GPU time.
    pub fn new(device: &Arc<Device>) -> Result<Self> {
        let timer = match GpuTimer::new(device) {
            Ok(t) => Some(t),
            Err(e) => {
                log::warn!("{e}; frames will carry no GPU time");
                None
            }
        };
        Ok(Self {
            commands: Commands::new(device)?,
            timer,
            staging: LevelStaging::default(),
            timeout: DEFAULT_TIMEOUT,
        })
    }

    /// Waits for the previous submission, then begins recording.
    pub fn begin(&mut self) -> Result<vk::CommandBuffer> {
        self.commands.begin()
    }

    /// The command buffer and fence, for uploads that stream through several submissions.
    pub fn commands(&mut self) -> &mut Commands {
        &mut self.commands
    }

    /// The staging buffer the current recording's skip-level copies read from.
    pub fn staging(&mut self) -> &mut LevelStaging {
        &mut self.staging
    }

    /// The timer whose timestamps the current recording may write.
    pub fn timer(&self) -> Option<&GpuTimer> {
        self.timer.as_ref()
    }

    /// Submits what was recorded since `begin` and waits for it.
    pub fn submit_and_wait(&mut self) -> Result<()> {
        self.commands.submit_and_wait(self.timeout)
    }

    /// The GPU time between the timestamps of the last completed submission.
    pub fn gpu_time(&self) -> Result<Option<Duration>> {
        self.timer.as_ref().map(GpuTimer::read).transpose()
    }

    /// Waits until no submission of the renderer is pending.
    pub fn wait_idle(&mut self) -> Result<()> {
        self.commands.wait(self.timeout)
    }
}
