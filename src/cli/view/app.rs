//! The window and its events (winit 0.30): mouse and keys change the camera and settings,
//! resizes and minimising recreate the swapchain, each redraw draws one frame; a scripted
//! run follows its camera path and resize schedule and closes after its last frame.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use ash::vk;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, ModifiersState, NamedKey};
use winit::window::{Window, WindowId};

use super::camera::{CameraPath, OrbitCamera};
use super::frames::FrameInput;
use super::frames::FRAMES_IN_FLIGHT;
use super::screenshot::Screenshot;
use super::viewer::Viewer;
use super::{IsoPath, Resize};
use crate::render::{Clip, ClipPlane, Method, Pick, RenderSettings, SeriesPlayer, MAX_BISECTIONS};
use crate::volume::Volume;

/// What `isocast view` was asked for.
pub struct Options {
    pub volume: Volume,
    pub settings: RenderSettings,
    pub quads: bool,
    pub frames: Option<u32>,
    pub camera_path: Option<CameraPath>,
    pub iso_path: Option<IsoPath>,
    pub resizes: Vec<Resize>,
    /// A time series to play (`volume` is its first step shown).
    pub series: Option<Playback>,
}

/// A time series in the window: its player, and how it plays.
pub struct Playback {
    pub player: SeriesPlayer,
    /// The step shown first.
    pub start: usize,
    /// Steps per second while playing (`None`: a step per frame drawn).
    pub fps: Option<f64>,
    pub playing: bool,
}

/// One drawn frame's times.
#[derive(Clone, Copy, Debug)]
pub struct FrameTime {
    pub iso: f32,
    /// The series step drawn.
    pub step: Option<usize>,
    /// The host's whole draw call: waiting for the frame slot, recording, submitting,
    /// presenting.
    pub draw_ms: f64,
    /// Since the previous frame's draw call returned.
    pub interval_ms: Option<f64>,
    /// The ray cast's GPU time, once read back.
    pub gpu_ms: Option<f64>,
}

/// What a run drew.
pub struct Outcome {
    /// The script's last frame's image.
    pub screenshot: Option<Screenshot>,
    pub frames: u32,
    /// GPU times of the ray casts read back (all but the last frames in flight).
    pub gpu_times: Vec<Duration>,
    /// Per drawn frame, in order.
    pub frame_times: Vec<FrameTime>,
    pub device: String,
}

/// Runs the window until it closes (or the script ends).
pub fn run(options: Options) -> Result<Outcome> {
    let event_loop = EventLoop::new()
        .context("opening the window system (no display? set DISPLAY, e.g. run under Xvfb)")?;
    let (lo, hi) = options.volume.value_range();
    let mut app = App {
        iso_step: ((hi - lo) / 200.0).max(1e-6) as f32,
        options,
        window: None,
        viewer: None,
        error: None,
        camera: OrbitCamera::default(),
        guides: true,
        drag: None,
        cursor: None,
        press_at: None,
        picked: None,
        modifiers: ModifiersState::empty(),
        drawn: 0,
        pending_redraws: FRAMES_IN_FLIGHT as u32 + 1,
        screenshot: None,
        gpu_time: None,
        gpu_times: Vec::new(),
        frame_times: Vec::new(),
        last_drawn: None,
        last_step: None,
        device: String::new(),
    };
    event_loop
        .run_app(&mut app)
        .context("running the window's event loop")?;
    // The viewer (and its device) go before the window.
    app.viewer = None;
    app.window = None;
    if let Some(e) = app.error {
        return Err(e);
    }
    Ok(Outcome {
        screenshot: app.screenshot,
        frames: app.drawn,
        gpu_times: app.gpu_times,
        frame_times: app.frame_times,
        device: app.device,
    })
}

struct App {
    options: Options,
    window: Option<Arc<Window>>,
    viewer: Option<Viewer>,
    error: Option<anyhow::Error>,
    camera: OrbitCamera,
    guides: bool,
    iso_step: f32,
    drag: Option<MouseButton>,
    cursor: Option<(f64, f64)>,
    /// Where the left button went down (a release there is a click).
    press_at: Option<(f64, f64)>,
    /// The last click's pick.
    picked: Option<Pick>,
    modifiers: ModifiersState,
    /// Frames drawn (presented) so far.
    drawn: u32,
    /// Interactive runs draw only after a change, and a few frames more to show its GPU time.
    pending_redraws: u32,
    screenshot: Option<Screenshot>,
    gpu_time: Option<Duration>,
    gpu_times: Vec<Duration>,
    frame_times: Vec<FrameTime>,
    /// When the previous draw call returned.
    last_drawn: Option<Instant>,
    /// When the series last changed step while playing.
    last_step: Option<Instant>,
    device: String,
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, error: anyhow::Error) {
        self.error.get_or_insert(error);
        event_loop.exit();
    }

    fn changed(&mut self) {
        self.pending_redraws = FRAMES_IN_FLIGHT as u32 + 1;
    }

    fn window_size(&self) -> vk::Extent2D {
        let size = self
            .window
            .as_ref()
            .map_or(PhysicalSize::new(1, 1), |w| w.inner_size());
        vk::Extent2D {
            width: size.width,
            height: size.height,
        }
    }

    fn title(&self) -> String {
        let s = &self.options.settings;
        let gpu = self.gpu_time.map_or("–".to_string(), |t| {
            format!("{:.2}", t.as_secs_f64() * 1e3)
        });
        let device = self.viewer.as_ref().map_or("", |v| v.device_name());
        let picked = self.picked.map_or(String::new(), |p| {
            let [x, y, z] = p.position;
            format!(" — picked ({x:.2}, {y:.2}, {z:.2}) value {:.3}", p.value)
        });
        let step = self.options.series.as_ref().map_or(String::new(), |p| {
            let n = p.player.series().len();
            let t = p.player.time().unwrap_or(p.start);
            let state = if p.playing { "playing" } else { "paused" };
            format!(" — step {t}/{} ({state}, space, ←/→)", n - 1)
        });
        format!(
            "isocast — {}{step} — iso {:.4} — {} ×{} — GPU {gpu} ms — {device}{picked}",
            self.options
                .series
                .as_ref()
                .map_or(self.options.volume.name.as_str(), |p| p
                    .player
                    .series()
                    .name()),
            s.iso,
            s.method.name(),
            s.bisections,
        )
    }

    fn draw(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let frames = self.options.frames;
        if let Some(frames) = frames {
            let due: Vec<Resize> = self
                .options
                .resizes
                .iter()
                .copied()
                .filter(|r| r.frame == self.drawn)
                .collect();
            for r in due {
                if let Some(window) = &self.window {
                    let _ = window.request_inner_size(PhysicalSize::new(r.width, r.height));
                }
            }
            if let Some(path) = &self.options.camera_path {
                self.camera = path.at(self.drawn, frames);
            }
            if let Some(path) = &self.options.iso_path {
                self.options.settings.iso = path.at(self.drawn, frames);
            }
        }
        let wanted = self.window_size();
        self.advance_series(frames.is_some())?;
        let Some(viewer) = self.viewer.as_mut() else {
            return Ok(());
        };
        let last = frames.is_some_and(|n| self.drawn + 1 == n);
        let input = FrameInput {
            camera: self.camera.camera(self.options.volume.extent()),
            settings: self.options.settings,
            guides: self.guides,
            screenshot: last,
        };
        let started = Instant::now();
        let Some(output) = viewer.draw(&input, wanted)? else {
            return Ok(());
        };
        let now = Instant::now();
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let step = self.options.series.as_ref().and_then(|p| p.player.time());
        self.frame_times.push(FrameTime {
            iso: input.settings.iso,
            step,
            draw_ms: ms(now - started),
            interval_ms: self.last_drawn.map(|t| ms(now - t)),
            gpu_ms: None,
        });
        self.last_drawn = Some(now);
        self.drawn += 1;
        if let Some((t, frame)) = output.gpu_time {
            self.gpu_time = Some(t);
            self.gpu_times.push(t);
            if let Some(f) = self.frame_times.get_mut(frame as usize) {
                f.gpu_ms = Some(ms(t));
            }
        }
        if last {
            self.screenshot = viewer.take_screenshot()?;
            event_loop.exit();
        }
        let title = self.title();
        if let Some(window) = &self.window {
            window.set_title(&title);
        }
        Ok(())
    }

    /// Plays the series on: a scripted run a step per frame (after the first), an
    /// interactive one a step per frame or at `--fps`.
    fn advance_series(&mut self, scripted: bool) -> Result<()> {
        let (Some(playback), Some(viewer)) = (self.options.series.as_mut(), self.viewer.as_mut())
        else {
            return Ok(());
        };
        if !playback.playing || self.drawn == 0 {
            return Ok(());
        }
        let due = match (scripted, playback.fps, self.last_step) {
            (false, Some(fps), Some(at)) => at.elapsed().as_secs_f64() >= 1.0 / fps,
            _ => true,
        };
        if due {
            let n = playback.player.series().len();
            let t = playback
                .player
                .time()
                .map_or(playback.start, |t| (t + 1) % n);
            viewer.set_time(&mut playback.player, t)?;
            self.last_step = Some(Instant::now());
        }
        Ok(())
    }

    /// Steps the series by `delta` (paused), as the arrow keys do.
    fn step_series(&mut self, delta: isize) -> Result<()> {
        let (Some(playback), Some(viewer)) = (self.options.series.as_mut(), self.viewer.as_mut())
        else {
            return Ok(());
        };
        playback.playing = false;
        let n = playback.player.series().len() as isize;
        let t = playback.player.time().unwrap_or(playback.start) as isize;
        viewer.set_time(&mut playback.player, (t + delta).rem_euclid(n) as usize)?;
        Ok(())
    }

    /// A cut through the point looked at, facing the viewer (the near half removed), or
    /// none again. The plane stays put while the camera moves.
    fn toggle_view_cut(&mut self) {
        let s = &mut self.options.settings;
        let caps = s.clip.caps;
        s.clip = if s.clip.is_active() {
            Clip::new(&[], None, caps).expect("an empty cut")
        } else {
            let camera = self.camera.camera(self.options.volume.extent());
            let towards_eye = (camera.eye - camera.look_at).normalize();
            let plane = ClipPlane::new(towards_eye.to_array(), towards_eye.dot(camera.look_at));
            Clip::new(&[plane], None, caps).expect("a finite plane")
        };
    }

    /// Picks the pixel under the cursor: printed as JSON on stdout and shown in the title.
    fn pick_at_cursor(&mut self) {
        let (Some((x, y)), Some(viewer)) = (self.cursor, self.viewer.as_mut()) else {
            return;
        };
        let input = FrameInput {
            camera: self.camera.camera(self.options.volume.extent()),
            settings: self.options.settings,
            guides: self.guides,
            screenshot: false,
        };
        match viewer.pick(&input, [x.max(0.0) as u32, y.max(0.0) as u32]) {
            Ok(pick) => {
                if let Ok(json) = serde_json::to_string(&pick) {
                    println!("{json}");
                }
                self.picked = pick;
                if let (Some(window), title) = (&self.window, self.title()) {
                    window.set_title(&title);
                }
            }
            Err(e) => log::warn!("pick failed: {e}"),
        }
    }

    fn key(&mut self, key: &Key, event_loop: &ActiveEventLoop) {
        let s = &mut self.options.settings;
        let coarse = if self.modifiers.shift_key() {
            10.0
        } else {
            1.0
        };
        match key {
            Key::Named(NamedKey::Escape) => event_loop.exit(),
            Key::Named(NamedKey::ArrowUp) => s.iso += self.iso_step * coarse,
            Key::Named(NamedKey::ArrowDown) => s.iso -= self.iso_step * coarse,
            Key::Named(NamedKey::PageUp) => s.iso += self.iso_step * 10.0,
            Key::Named(NamedKey::PageDown) => s.iso -= self.iso_step * 10.0,
            Key::Named(NamedKey::Space) => {
                if let Some(p) = self.options.series.as_mut() {
                    p.playing = !p.playing;
                    self.last_step = None;
                }
            }
            Key::Named(NamedKey::ArrowRight) | Key::Named(NamedKey::ArrowLeft) => {
                let delta = if *key == Key::Named(NamedKey::ArrowRight) {
                    1
                } else {
                    -1
                };
                if let Err(e) = self.step_series(delta) {
                    self.fail(event_loop, e);
                    return;
                }
            }
            Key::Character(c) => match c.as_str() {
                "q" | "Q" => event_loop.exit(),
                "m" | "M" => {
                    let i = Method::ALL.iter().position(|&m| m == s.method).unwrap_or(0);
                    let step = if self.modifiers.shift_key() {
                        Method::ALL.len() - 1
                    } else {
                        1
                    };
                    s.method = Method::ALL[(i + step) % Method::ALL.len()];
                }
                "]" => s.bisections = (s.bisections + 1).min(MAX_BISECTIONS),
                "[" => s.bisections = s.bisections.saturating_sub(1),
                "k" | "K" => s.skipping = !s.skipping,
                "c" | "C" => self.toggle_view_cut(),
                "x" | "X" => s.clip.caps = !s.clip.caps,
                "g" | "G" => self.guides = !self.guides,
                "r" | "R" => self.camera = OrbitCamera::default(),
                "+" | "=" => self.camera.zoom_by(1.0),
                "-" => self.camera.zoom_by(-1.0),
                _ => return,
            },
            _ => return,
        }
        self.changed();
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        let s = &self.options.settings;
        let attributes = Window::default_attributes()
            .with_title("isocast")
            .with_inner_size(PhysicalSize::new(s.width, s.height));
        let made = event_loop
            .create_window(attributes)
            .context("creating the window")
            .map(Arc::new)
            .and_then(|window| {
                let mut viewer = Viewer::new(
                    &window,
                    &self.options.volume,
                    self.options.quads,
                    self.options.frames.is_none(),
                    self.options.series.is_none(),
                )?;
                if let Some(p) = self.options.series.as_mut() {
                    viewer.set_time(&mut p.player, p.start)?;
                }
                Ok((window, viewer))
            });
        match made {
            Ok((window, viewer)) => {
                self.device = viewer.device_name().to_string();
                self.window = Some(window);
                self.viewer = Some(viewer);
                let title = self.title();
                if let Some(w) = &self.window {
                    w.set_title(&title);
                    w.request_redraw();
                }
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                let wanted = vk::Extent2D {
                    width: size.width,
                    height: size.height,
                };
                if let Some(viewer) = self.viewer.as_mut() {
                    if viewer.extent() != Some(wanted) {
                        if let Err(e) = viewer.recreate(wanted) {
                            self.fail(event_loop, e);
                        }
                    }
                }
                self.changed();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.draw(event_loop) {
                    self.fail(event_loop, e);
                }
            }
            WindowEvent::ModifiersChanged(m) => self.modifiers = m.state(),
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                self.key(&event.logical_key, event_loop);
            }
            WindowEvent::MouseInput { state, button, .. } => {
                // A left click that did not drag picks the pixel under the cursor.
                if state == ElementState::Released
                    && button == MouseButton::Left
                    && self.press_at == self.cursor
                {
                    self.pick_at_cursor();
                }
                self.press_at = self.cursor.filter(|_| state == ElementState::Pressed);
                self.drag = (state == ElementState::Pressed).then_some(button);
            }
            WindowEvent::CursorMoved { position, .. } => {
                let (x, y) = (position.x, position.y);
                if let (Some(button), Some((px, py))) = (self.drag, self.cursor) {
                    let (dx, dy) = ((x - px) as f32, (y - py) as f32);
                    let pan = button != MouseButton::Left || self.modifiers.shift_key();
                    if pan {
                        let height = self.window_size().height as f32;
                        self.camera.pan_by(dx, dy, height);
                    } else {
                        self.camera.orbit_by(dx, dy);
                    }
                    self.changed();
                }
                self.cursor = Some((x, y));
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                if self.modifiers.control_key() {
                    self.options.settings.iso += steps * self.iso_step;
                } else {
                    self.camera.zoom_by(steps);
                }
                self.changed();
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let scripted = self.options.frames.is_some();
        let playing = self.options.series.as_ref().is_some_and(|p| p.playing);
        if scripted || playing || self.pending_redraws > 0 {
            self.pending_redraws = self.pending_redraws.saturating_sub(1);
            event_loop.set_control_flow(ControlFlow::Poll);
            if let Some(w) = &self.window {
                w.request_redraw();
            }
        } else {
            event_loop.set_control_flow(ControlFlow::Wait);
        }
    }
}
