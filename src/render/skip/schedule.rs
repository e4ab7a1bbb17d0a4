//! How the per-cell distance build is spread over frames: the build of a set of iso
//! values is a sequence of slices (one section, one stage, one slab of z), taken in an
//! order that respects the stages' dependencies, a bounded number of cells per frame; and
//! the budget that turns a share of the frame's GPU time into cells, from the measured
//! cost of earlier slices. Pure host logic: recording the slices is distance.rs's.
//!
//! Order: section by section, and within a section stage by stage over the whole z range.
//! Stages 0–2 only read the previous stage at the same z, but stage 3 (the transform along
//! z) reads its neighbours' slabs, so every stage is finished before the next begins.

use std::time::Duration;

/// Stages of one section's build (glsl/distance.comp).
pub(crate) const STAGES: u32 = 4;
/// Slabs are whole workgroups along z (local_size_z of glsl/distance.comp), except the
/// last one of a stage.
const SLAB_ALIGN: u32 = 4;

/// One dispatch of the build: stage `stage` of section `section` over cells
/// `z_first..z_end` along z (the whole x and y range).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Slice {
    pub section: u32,
    pub stage: u32,
    pub z_first: u32,
    pub z_end: u32,
}

/// Where a build stands: the sections still to build (bit k: section k), the one in
/// progress and how far it got.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct BuildCursor {
    /// Sections queued, not yet started (bit k: section k).
    queued: u8,
    /// The section in progress, its stage and the next z.
    current: Option<(u32, u32, u32)>,
    /// Cells along z.
    depth: u32,
}

impl BuildCursor {
    /// A cursor with nothing to build, over a grid `depth` cells deep.
    pub fn new(depth: u32) -> Self {
        Self {
            queued: 0,
            current: None,
            depth,
        }
    }

    /// Queues `sections` (bit k: section k) unless already queued or in progress.
    pub fn queue(&mut self, sections: u8) {
        let started = self.current.map_or(0, |(s, _, _)| 1u8 << s);
        self.queued |= sections & !started;
    }

    /// Sections queued or in progress (bit k: section k).
    #[cfg(test)]
    pub fn pending(&self) -> u8 {
        self.queued | self.current.map_or(0, |(s, _, _)| 1u8 << s)
    }

    /// Whether nothing is left to build.
    #[cfg(test)]
    pub fn is_idle(&self) -> bool {
        self.pending() == 0
    }

    /// The next slices, in order, together covering at most `budget` slab cells along z
    /// (`None`: no bound) but at least one slab, so that every call makes progress; and
    /// the sections those slices finish (bit k: section k).
    pub fn take(&mut self, budget: Option<u64>) -> (Vec<Slice>, u8) {
        let mut slices = Vec::new();
        let mut finished = 0u8;
        let mut left = budget.unwrap_or(u64::MAX);
        loop {
            if self.current.is_none() {
                if self.queued == 0 {
                    break;
                }
                let section = self.queued.trailing_zeros();
                self.queued &= !(1 << section);
                self.current = Some((section, 0, 0));
            }
            let Some((section, stage, z)) = self.current else {
                break;
            };
            // Whole slabs within the budget, or the rest of the stage; one slab at least.
            let rest = self.depth - z;
            let len = if u64::from(rest) <= left {
                rest
            } else {
                (left / u64::from(SLAB_ALIGN) * u64::from(SLAB_ALIGN)) as u32
            };
            let len = match (len, slices.is_empty()) {
                (0, true) => SLAB_ALIGN.min(rest),
                (0, false) => break,
                (len, _) => len,
            };
            slices.push(Slice {
                section,
                stage,
                z_first: z,
                z_end: z + len,
            });
            left = left.saturating_sub(u64::from(len));
            let z = z + len;
            self.current = if z < self.depth {
                Some((section, stage, z))
            } else if stage + 1 < STAGES {
                Some((section, stage + 1, 0))
            } else {
                finished |= 1 << section;
                None
            };
        }
        (slices, finished)
    }
}

/// The build's share of a frame: how many z cells of slabs a frame may take, from the
/// measured GPU time per slab cell of earlier slices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SliceBudget {
    /// GPU time per z cell of a slab (a whole x-y slice of the grid), once measured.
    per_cell: Option<Duration>,
}

/// The build's share of the last frame's GPU time that each later frame spends on it.
pub(crate) const BUILD_SHARE: f64 = 0.25;
/// The build time per frame when no frame time is known yet.
const DEFAULT_TARGET: Duration = Duration::from_millis(10);
/// Slab cells per frame until a slice has been timed.
const FIRST_SLABS: u64 = SLAB_ALIGN as u64;

impl SliceBudget {
    pub fn new() -> Self {
        Self { per_cell: None }
    }

    /// Records that slices covering `cells` slab cells took `time` on the GPU (a
    /// running estimate: the mean of the new measurement and the old estimate).
    pub fn observe(&mut self, cells: u64, time: Duration) {
        if cells == 0 {
            return;
        }
        let measured = time / cells.min(u64::from(u32::MAX)) as u32;
        self.per_cell = Some(match self.per_cell {
            Some(old) => (old + measured) / 2,
            None => measured,
        });
    }

    /// Slab cells a frame may take when the last frame's ray cast took `frame` (None:
    /// unknown): `BUILD_SHARE` of it at the measured cost, at least one slab.
    pub fn cells_for(&self, frame: Option<Duration>) -> u64 {
        let target = frame.map_or(DEFAULT_TARGET, |f| f.mul_f64(BUILD_SHARE));
        match self.per_cell {
            Some(per_cell) if !per_cell.is_zero() => {
                ((target.as_secs_f64() / per_cell.as_secs_f64()) as u64).max(1)
            }
            Some(_) => u64::MAX,
            None => FIRST_SLABS,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs a cursor to the end in takes of `budget`, returning every take's slices.
    fn run(cursor: &mut BuildCursor, budget: Option<u64>) -> Vec<(Vec<Slice>, u8)> {
        let mut takes = Vec::new();
        while !cursor.is_idle() {
            takes.push(cursor.take(budget));
            assert!(takes.len() < 10_000, "no progress");
        }
        takes
    }

    /// Every stage of every queued section covers 0..depth exactly once, in stage order,
    /// each stage of a section after the previous one is complete, sections one at a time
    /// in the order `sections`, and a section is reported finished with its last stage's
    /// last slab.
    fn check_order(takes: &[(Vec<Slice>, u8)], sections: &[u32], depth: u32) {
        let slices: Vec<(usize, Slice)> = takes
            .iter()
            .enumerate()
            .flat_map(|(i, (s, _))| s.iter().map(move |&s| (i, s)))
            .collect();
        let mut expected = Vec::new();
        for &section in sections {
            for stage in 0..STAGES {
                let mut z = 0;
                for (_, s) in slices
                    .iter()
                    .filter(|(_, s)| s.section == section && s.stage == stage)
                {
                    assert_eq!(s.z_first, z, "{s:?} continues the stage");
                    assert!(s.z_end > s.z_first);
                    assert!(s.z_end == depth || (s.z_end - s.z_first) % SLAB_ALIGN == 0);
                    z = s.z_end;
                }
                assert_eq!(z, depth, "section {section} stage {stage} covers the grid");
                expected.push((section, stage));
            }
        }
        // Slices come section by section, stage by stage.
        let mut seen: Vec<(u32, u32)> = slices.iter().map(|(_, s)| (s.section, s.stage)).collect();
        seen.dedup();
        assert_eq!(seen, expected);
        for &section in sections {
            let last = slices
                .iter()
                .rfind(|(_, s)| s.section == section)
                .unwrap()
                .0;
            for (i, (_, finished)) in takes.iter().enumerate() {
                assert_eq!(
                    finished & (1 << section) != 0,
                    i == last,
                    "section {section}"
                );
            }
        }
    }

    #[test]
    fn slices_cover_every_stage_in_order_for_any_budget() {
        for depth in [1, 3, 4, 9, 31, 255] {
            for budget in [
                None,
                Some(0),
                Some(1),
                Some(5),
                Some(8),
                Some(100),
                Some(1000),
            ] {
                for sections in [1u8, 0b1010_0110, u8::MAX] {
                    let mut cursor = BuildCursor::new(depth);
                    cursor.queue(sections);
                    let takes = run(&mut cursor, budget);
                    let order: Vec<u32> = (0..8).filter(|k| sections & (1 << k) != 0).collect();
                    check_order(&takes, &order, depth);
                    let slab = |s: &Slice| u64::from(s.z_end - s.z_first);
                    for (slices, _) in &takes {
                        let cells: u64 = slices.iter().map(slab).sum();
                        match budget {
                            // One slab at least, else within the budget.
                            Some(b) if cells > b => {
                                assert_eq!(slices.len(), 1);
                                assert!(slab(&slices[0]) <= u64::from(SLAB_ALIGN));
                            }
                            _ => {}
                        }
                    }
                    if budget.is_none() {
                        assert_eq!(takes.len(), 1, "no budget: one take");
                    }
                }
            }
        }
    }

    #[test]
    fn sections_queued_mid_build_follow_and_are_not_built_twice() {
        let mut cursor = BuildCursor::new(16);
        cursor.queue(0b0000_0100);
        let (first, _) = cursor.take(Some(8));
        assert!(first.iter().all(|s| s.section == 2 && s.stage == 0));
        // Queueing the section in progress again changes nothing; a new one comes after.
        cursor.queue(0b0000_0101);
        assert_eq!(cursor.pending(), 0b0000_0101 | 0b0000_0100);
        let mut takes = vec![(first, 0)];
        takes.extend(run(&mut cursor, Some(8)));
        let order: Vec<u32> = takes
            .iter()
            .flat_map(|(s, _)| s.iter().map(|s| s.section))
            .fold(Vec::new(), |mut v, s| {
                if v.last() != Some(&s) {
                    v.push(s);
                }
                v
            });
        assert_eq!(order, vec![2, 0]);
        check_order(&takes, &[2, 0], 16);
    }

    #[test]
    fn the_budget_takes_its_share_of_the_frame_at_the_measured_cost() {
        let mut budget = SliceBudget::new();
        assert_eq!(budget.cells_for(None), FIRST_SLABS);
        // 40 cells in 20 ms: 0.5 ms a cell; a quarter of an 80 ms frame is 20 ms.
        budget.observe(40, Duration::from_millis(20));
        assert_eq!(budget.cells_for(Some(Duration::from_millis(80))), 40);
        // The default target without a frame time: 10 ms.
        assert_eq!(budget.cells_for(None), 20);
        // A slower measurement moves the estimate halfway: 0.75 ms a cell.
        budget.observe(10, Duration::from_millis(10));
        assert_eq!(budget.cells_for(Some(Duration::from_millis(60))), 20);
        // Never below one cell.
        assert_eq!(budget.cells_for(Some(Duration::from_micros(1))), 1);
        budget.observe(0, Duration::from_secs(1));
        assert_eq!(budget.cells_for(Some(Duration::from_millis(60))), 20);
    }
}
