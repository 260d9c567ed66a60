//! `cubeflect view`: the technique in a window, in real time. A winit window
//! with a Vulkan swapchain; each frame the renderer draws the scene into its
//! main target (two frames in flight), the present pass averages it into the
//! swapchain image with the overlay on top, and keys change the technique
//! live by rebuilding the renderer between frames.

pub mod controls;
pub mod present;
pub mod script;
pub mod text;

use crate::error::{Error, Result};
use crate::render::{Frame, Output, Renderer, FRAMES_IN_FLIGHT};
use crate::scene::{Lookup, RenderSettings, Scene, Strategy, UpdateMode, MAX_BOUNCES};
use crate::vk::swapchain::{Surface, Swapchain, SwapchainDesc};
use crate::vk::{Device, DeviceOptions, Semaphore, Serial, SubmitSync};
use crate::Job;
use ash::vk;
use controls::{Action, Button, Controls, Input, Key, Pose};
use present::PresentPass;
use script::{Script, Step};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;
use text::OverlayText;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::{Window, WindowId};

/// Smallest and largest cube size the arrow keys reach.
const CUBE_MIN: u32 = 8;
const CUBE_MAX: u32 = 2048;
/// Frame times averaged for the overlay.
const FRAME_TIME_WINDOW: usize = 30;

/// How the viewer runs, besides the scene and its render flags.
#[derive(Debug, Clone, Default)]
pub struct ViewOptions {
    /// The window's inner size (default: the scene's width x height).
    pub size: Option<(u32, u32)>,
    pub vsync: bool,
    /// Quit after this many frames.
    pub frames: Option<u64>,
    /// Write the last presented image here.
    pub screenshot: Option<PathBuf>,
    pub script: Option<Script>,
    /// Start with the overlay shown.
    pub overlay: bool,
    /// Advance the animation 1/fps seconds a frame (frame i shows
    /// `time + i / fps`) instead of following the clock.
    pub fps: Option<f64>,
}

/// What a viewing session did.
#[derive(Debug, Clone)]
pub struct ViewReport {
    pub frames: u64,
    pub seconds: f64,
    /// Median and mean wall time between presents, over every frame after the first.
    pub median_frame_ms: f64,
    pub mean_frame_ms: f64,
    pub screenshots: Vec<PathBuf>,
    /// The most frames that were on the GPU at once.
    pub max_in_flight: usize,
    /// The window title when the session ended.
    pub title: String,
}

/// Opens the window and runs until the window closes, Esc, `--frames` or
/// the script's `quit`. The scene is loaded (and its errors reported) before
/// any window opens; no display is `Error::NoDisplay`.
pub fn run(job: &Job, options: &ViewOptions) -> Result<ViewReport> {
    crate::check_time(job.time)?;
    if let Some(f) = options.fps {
        crate::check_frames(1, f)?;
    }
    if let Some(n) = options.frames {
        if n == 0 || n > u64::from(crate::MAX_FRAMES) * 100 {
            return Err(Error::BadInput(format!(
                "--frames must be between 1 and {}, got {n}",
                u64::from(crate::MAX_FRAMES) * 100
            )));
        }
    }
    if let Some(p) = &options.screenshot {
        crate::check_output_path("--screenshot", p)?;
    }
    let mut scene = Scene::load(&job.scene, &job.overrides)?;
    if let Some((w, h)) = options.size {
        check_size(w, h)?;
        scene.render.width = w;
        scene.render.height = h;
    }
    scene.set_time(job.time);
    let event_loop = EventLoop::new().map_err(|e| {
        Error::NoDisplay(format!(
            "cannot open a window: {e}. `cubeflect view` needs a display (X11: set DISPLAY, or run it under xvfb-run); `cubeflect render {}` writes the picture to a PNG without one",
            job.scene.display()
        ))
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        job,
        options,
        scene_camera: scene.camera,
        scene,
        live: None,
        error: None,
        controls: Controls::default(),
        overlay: options.overlay,
        paused: false,
        anim_steps: 0,
        anim_seconds: 0.0,
        frame: 0,
        script_done_for: None,
        quit: false,
        last_screenshot: false,
        shot_request: None,
        swapchain_dirty: false,
        occluded: false,
        hidden: false,
        rebuild: false,
        in_flight: VecDeque::new(),
        max_in_flight: 0,
        last_present: None,
        frame_times: VecDeque::new(),
        all_frame_ms: Vec::new(),
        last_frame: None,
        screenshots: Vec::new(),
        title: String::new(),
        started: Instant::now(),
        cursor: None,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| Error::NoDisplay(format!("the window's event loop failed: {e}")))?;
    if let Some(e) = app.error.take() {
        return Err(e);
    }
    let Some(live) = app.live.take() else {
        return Err(Error::NoDisplay(
            "the window system never gave the viewer a window".into(),
        ));
    };
    let device = live.device.clone();
    drop(live);
    Device::close(device)?;
    let mut sorted = app.all_frame_ms.clone();
    sorted.sort_by(f64::total_cmp);
    Ok(ViewReport {
        frames: app.frame,
        seconds: app.started.elapsed().as_secs_f64(),
        median_frame_ms: sorted.get(sorted.len() / 2).copied().unwrap_or(0.0),
        mean_frame_ms: sorted.iter().sum::<f64>() / sorted.len().max(1) as f64,
        screenshots: app.screenshots,
        max_in_flight: app.max_in_flight,
        title: app.title,
    })
}

fn check_size(w: u32, h: u32) -> Result<()> {
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(Error::BadInput(format!(
            "--size must be WxH with sides from 1 to 16384, got {w}x{h}"
        )));
    }
    Ok(())
}

/// What exists once the window does; dropped in field order after the GPU
/// is idle (see `Drop`): the renderer and passes before the swapchain, the
/// swapchain before its surface, the surface before its window.
struct Live {
    renderer: Renderer,
    present: PresentPass,
    swapchain: Swapchain,
    surface: Surface,
    /// Per frame slot: signalled when its swapchain image is acquired.
    acquired: Vec<Semaphore>,
    /// The settings the renderer was made with (restored when a switch fails).
    built: RenderSettings,
    window: Window,
    device: Arc<Device>,
}

impl Drop for Live {
    fn drop(&mut self) {
        if let Err(e) = self.device.wait_idle() {
            log::error!("waiting for the GPU before closing the window: {e}");
        }
    }
}

/// A frame submitted and not yet retired.
struct InFlight {
    slot: usize,
    present: Serial,
    screenshot: Option<PathBuf>,
}

struct App<'a> {
    job: &'a Job,
    options: &'a ViewOptions,
    /// The scene with the current settings, posed for the last frame.
    scene: Scene,
    /// The scene file's camera (its eye moves with `set_time` if it orbits).
    scene_camera: crate::scene::Camera,
    live: Option<Live>,
    error: Option<Error>,
    controls: Controls,
    overlay: bool,
    paused: bool,
    /// Frames the animation has advanced (with `fps`) and seconds (without).
    anim_steps: u64,
    anim_seconds: f64,
    /// Frames presented so far; the next frame's number.
    frame: u64,
    /// The frame whose script events were applied (a frame may be retried).
    script_done_for: Option<u64>,
    quit: bool,
    /// The next frame is the last and writes `--screenshot`.
    last_screenshot: bool,
    shot_request: Option<PathBuf>,
    swapchain_dirty: bool,
    /// The window system says the window is fully covered.
    occluded: bool,
    /// Not rendering: minimised or covered.
    hidden: bool,
    rebuild: bool,
    in_flight: VecDeque<InFlight>,
    max_in_flight: usize,
    last_present: Option<Instant>,
    frame_times: VecDeque<f64>,
    all_frame_ms: Vec<f64>,
    /// The last retired frame's figures.
    last_frame: Option<Frame>,
    screenshots: Vec<PathBuf>,
    title: String,
    started: Instant,
    cursor: Option<(f64, f64)>,
}

impl ApplicationHandler for App<'_> {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.live.is_some() || self.error.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(live) => self.live = Some(live),
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let input = match event {
            WindowEvent::CloseRequested => {
                self.request_quit();
                None
            }
            WindowEvent::Resized(_) => {
                self.swapchain_dirty = true;
                None
            }
            WindowEvent::Occluded(covered) => {
                self.occluded = covered;
                None
            }
            WindowEvent::KeyboardInput { event, .. } => {
                let key = match event.physical_key {
                    PhysicalKey::Code(code) => key_of(code),
                    PhysicalKey::Unidentified(_) => None,
                };
                key.map(|k| match event.state {
                    ElementState::Pressed => Input::KeyDown(k),
                    ElementState::Released => Input::KeyUp(k),
                })
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let b = match button {
                    MouseButton::Left => Some(Button::Left),
                    MouseButton::Right => Some(Button::Right),
                    _ => None,
                };
                b.map(|b| match state {
                    ElementState::Pressed => Input::ButtonDown(b),
                    ElementState::Released => Input::ButtonUp(b),
                })
            }
            WindowEvent::CursorMoved { position, .. } => {
                let last = self.cursor.replace((position.x, position.y));
                last.map(|(x, y)| Input::Motion {
                    dx: position.x - x,
                    dy: position.y - y,
                })
            }
            WindowEvent::CursorLeft { .. } => {
                self.cursor = None;
                None
            }
            WindowEvent::MouseWheel { delta, .. } => Some(Input::Wheel(match delta {
                MouseScrollDelta::LineDelta(_, y) => f64::from(y),
                MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
            })),
            _ => None,
        };
        if let Some(i) = input {
            self.input(i);
        }
        if self.quit && self.in_flight.is_empty() && !self.last_screenshot {
            event_loop.exit();
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if self.live.is_none() || self.error.is_some() {
            return;
        }
        match self.step() {
            Ok(true) => {}
            Ok(false) => event_loop.exit(),
            Err(e) => self.fail(event_loop, e),
        }
    }
}

/// The window's objects, which exist from `resumed` on (frames are drawn
/// only then).
fn opened(live: &mut Option<Live>) -> Result<&mut Live> {
    live.as_mut().ok_or_else(|| Error::NoDisplay("no window".into()))
}

fn key_of(code: KeyCode) -> Option<Key> {
    use KeyCode as K;
    let letters = [
        (K::KeyA, 'a'),
        (K::KeyB, 'b'),
        (K::KeyC, 'c'),
        (K::KeyD, 'd'),
        (K::KeyE, 'e'),
        (K::KeyF, 'f'),
        (K::KeyG, 'g'),
        (K::KeyH, 'h'),
        (K::KeyI, 'i'),
        (K::KeyJ, 'j'),
        (K::KeyK, 'k'),
        (K::KeyL, 'l'),
        (K::KeyM, 'm'),
        (K::KeyN, 'n'),
        (K::KeyO, 'o'),
        (K::KeyP, 'p'),
        (K::KeyQ, 'q'),
        (K::KeyR, 'r'),
        (K::KeyS, 's'),
        (K::KeyT, 't'),
        (K::KeyU, 'u'),
        (K::KeyV, 'v'),
        (K::KeyW, 'w'),
        (K::KeyX, 'x'),
        (K::KeyY, 'y'),
        (K::KeyZ, 'z'),
    ];
    if let Some(&(_, c)) = letters.iter().find(|(k, _)| *k == code) {
        return Some(Key::Char(c));
    }
    Some(match code {
        K::Space => Key::Space,
        K::Escape => Key::Escape,
        K::F1 => Key::F1,
        K::ArrowUp => Key::Up,
        K::ArrowDown => Key::Down,
        K::ArrowLeft => Key::Left,
        K::ArrowRight => Key::Right,
        _ => return None,
    })
}

fn update_name(mode: UpdateMode) -> String {
    match mode {
        UpdateMode::OnChange => "on-change".into(),
        UpdateMode::Always => "always".into(),
        UpdateMode::Once => "once".into(),
        UpdateMode::Every(n) => format!("every {n}"),
    }
}

fn next_in<T: Copy + PartialEq>(all: &[T], now: T) -> T {
    let i = all.iter().position(|&x| x == now).unwrap_or(0);
    all[(i + 1) % all.len()]
}

impl App<'_> {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: Error) {
        self.error = Some(e);
        event_loop.exit();
    }

    fn request_quit(&mut self) {
        if self.quit {
            return;
        }
        self.quit = true;
        // Without --frames, --screenshot takes one more frame, the last.
        self.last_screenshot = self.options.screenshot.is_some() && self.options.frames.is_none();
    }

    /// The window, device, swapchain, present pass and renderer.
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<Live> {
        let (w, h) = (self.scene.render.width, self.scene.render.height);
        let attributes = Window::default_attributes()
            .with_title(format!("cubeflect view {}", self.job.scene.display()))
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = event_loop
            .create_window(attributes)
            .map_err(|e| Error::NoDisplay(format!("cannot open a window: {e}")))?;
        let display = window
            .display_handle()
            .map_err(|e| Error::NoDisplay(format!("the window has no display handle: {e}")))?
            .as_raw();
        let handle = window
            .window_handle()
            .map_err(|e| Error::NoDisplay(format!("the window has no handle: {e}")))?
            .as_raw();
        let device = Device::new(&DeviceOptions {
            validation: self.job.validation,
            window_extensions: Surface::required_extensions(display)?,
            ..Default::default()
        })?;
        let surface = Surface::new(&device, display, handle)?;
        let swapchain = self.make_swapchain(&device, &surface, None)?;
        let mut present = PresentPass::new(&device, swapchain.format)?;
        present.set_swapchain(&swapchain)?;
        self.scene.render.width = swapchain.extent.width;
        self.scene.render.height = swapchain.extent.height;
        let renderer = Renderer::with_output(&device, &self.scene, Output::Sampled)?;
        present.set_source(renderer.main_color().0);
        let acquired = (0..FRAMES_IN_FLIGHT)
            .map(|i| Semaphore::new(&device, &format!("frame slot {i} image acquired")))
            .collect::<Result<Vec<_>>>()?;
        log::info!(
            "window {}x{}, {:?} ({:?}), {} swapchain images",
            swapchain.extent.width,
            swapchain.extent.height,
            swapchain.format,
            swapchain.present_mode,
            swapchain.images.len()
        );
        Ok(Live {
            built: self.scene.render.clone(),
            renderer,
            present,
            swapchain,
            surface,
            acquired,
            window,
            device,
        })
    }

    fn make_swapchain(&self, device: &Arc<Device>, surface: &Surface, old: Option<&Swapchain>) -> Result<Swapchain> {
        let desc = SwapchainDesc {
            extent: vk::Extent2D {
                width: self.scene.render.width,
                height: self.scene.render.height,
            },
            vsync: self.options.vsync,
        };
        Swapchain::new(device, surface, &desc, old)
    }

    /// The scene camera's pose now.
    fn scene_pose(&self) -> Pose {
        let c = &self.scene.camera;
        Pose {
            eye: c.eye,
            target: c.target,
            up: c.up,
        }
    }

    fn input(&mut self, input: Input) {
        let pose = self.scene_pose();
        if let Some(a) = self.controls.input(input, pose) {
            self.act(a);
        }
    }

    /// Applies a key's action to the settings; technique changes rebuild the
    /// renderer before the next frame.
    fn act(&mut self, action: Action) {
        let r = &mut self.scene.render;
        match action {
            Action::Pause => self.paused = !self.paused,
            Action::ResetCamera => {}
            Action::NextStrategy => {
                r.strategy = next_in(&Strategy::ALL, r.strategy);
                r.origin.strategy_chosen = true;
                self.rebuild = true;
            }
            Action::NextLookup => {
                r.lookup = next_in(&Lookup::ALL, r.lookup);
                self.rebuild = true;
            }
            Action::Bounces(d) => {
                let b = r.bounces.saturating_add_signed(d).min(MAX_BOUNCES);
                self.rebuild |= b != r.bounces;
                r.bounces = b;
            }
            Action::CubeSize(d) => {
                let now = if r.cube_auto {
                    crate::scene::AUTO_CUBE_MAX
                } else {
                    r.cube_size
                };
                let c = if d > 0 { now.saturating_mul(2) } else { now / 2 }.clamp(CUBE_MIN, CUBE_MAX);
                self.rebuild |= c != r.cube_size || r.cube_auto;
                r.cube_size = c;
                r.cube_auto = false;
            }
            Action::ToggleSkipping => r.no_skip = !r.no_skip,
            Action::NextUpdateMode => {
                let now = self
                    .scene
                    .reflectors()
                    .next()
                    .map_or(UpdateMode::OnChange, |i| self.scene.objects[i].probe_update.mode);
                let next = next_in(
                    &[
                        UpdateMode::OnChange,
                        UpdateMode::Always,
                        UpdateMode::Every(4),
                        UpdateMode::Once,
                    ],
                    now,
                );
                let mirrors: Vec<usize> = self.scene.reflectors().collect();
                for i in mirrors {
                    self.scene.objects[i].probe_update.mode = next;
                }
            }
            Action::Screenshot => {
                let stem = self
                    .job
                    .scene
                    .file_stem()
                    .map_or("view".into(), |s| s.to_string_lossy().into_owned());
                self.shot_request = Some(PathBuf::from(format!("{stem}_view_{:05}.png", self.frame)));
            }
            Action::ToggleOverlay => self.overlay = !self.overlay,
            Action::Quit => self.request_quit(),
        }
    }

    /// Applies this frame's script events (once, however often it is retried).
    fn run_script(&mut self) {
        if self.script_done_for == Some(self.frame) {
            return;
        }
        self.script_done_for = Some(self.frame);
        let Some(script) = &self.options.script else {
            return;
        };
        let steps: Vec<Step> = script.at(self.frame).map(|e| e.step.clone()).collect();
        for step in steps {
            match step {
                Step::Input(inputs) => inputs.into_iter().for_each(|i| self.input(i)),
                Step::Resize(w, h) => {
                    if let Some(live) = &self.live {
                        let _ = live.window.request_inner_size(winit::dpi::PhysicalSize::new(w, h));
                        self.swapchain_dirty = true;
                    }
                }
                Step::Screenshot(p) => self.shot_request = Some(p),
                Step::Quit => self.request_quit(),
            }
        }
    }

    /// Retires the oldest frame in flight: its figures, its screenshot.
    fn retire_oldest(&mut self) -> Result<()> {
        let Some(f) = self.in_flight.pop_front() else {
            return Ok(());
        };
        let live = opened(&mut self.live)?;
        let frame = live.renderer.finish()?;
        live.device.wait(f.present)?;
        let exr = f.screenshot.as_deref().is_some_and(crate::output::is_exr);
        if let Some(path) = f.screenshot.clone().filter(|_| exr) {
            // The linear picture before the tone map, read from the main
            // pass's colour: this frame was rendered alone (see `step`).
            let img = live.renderer.read_sampled_image(self.scene.render.ssaa)?;
            crate::output::write_exr_atomic(&img, &path)?;
            log::info!("wrote {}", path.display());
            self.screenshots.push(path);
        } else if let Some(path) = f.screenshot {
            let img = live
                .present
                .screenshot(f.slot, &live.swapchain)
                .ok_or_else(|| Error::NoDevice("the screenshot was not copied back".into()))?;
            crate::output::write_png_atomic(&img, &path)?;
            log::info!("wrote {}", path.display());
            self.screenshots.push(path);
        }
        self.last_frame = Some(frame);
        Ok(())
    }

    fn drain(&mut self) -> Result<()> {
        while !self.in_flight.is_empty() {
            self.retire_oldest()?;
        }
        Ok(())
    }

    /// One frame. False once the viewer should close.
    fn step(&mut self) -> Result<bool> {
        if self.quit && !self.last_screenshot {
            self.drain()?;
            return Ok(false);
        }
        if self.live.is_none() {
            return Ok(false);
        }
        let Some(extent) = self.shown_extent()? else {
            std::thread::sleep(std::time::Duration::from_millis(20));
            return Ok(true);
        };
        self.run_script();
        if self.swapchain_dirty {
            self.remake_swapchain(extent)?;
        }
        if self.rebuild {
            self.drain()?;
            self.rebuild_renderer()?;
        }
        while self.in_flight.len() >= FRAMES_IN_FLIGHT {
            self.retire_oldest()?;
        }
        // First the image: a frame that finds the swapchain out of date is
        // tried again (after remaking it) with nothing else changed.
        let slot = (self.frame % FRAMES_IN_FLIGHT as u64) as usize;
        let live = opened(&mut self.live)?;
        let Some(image) = live.swapchain.acquire(live.acquired[slot].raw)? else {
            self.swapchain_dirty = true;
            return Ok(true);
        };
        let now = Instant::now();
        let (time, wall_dt) = self.pose_scene(now);
        let last = self.last_screenshot || self.options.frames.is_some_and(|n| self.frame + 1 >= n);
        let screenshot = match (&self.shot_request, last) {
            (Some(p), _) => Some(p.clone()),
            (None, true) => self.options.screenshot.clone(),
            _ => None,
        };
        // An EXR screenshot reads the main pass's colour, which every frame
        // shares: that frame is the only one in flight, start to finish.
        let alone = screenshot.as_deref().is_some_and(crate::output::is_exr);
        if alone {
            self.drain()?;
        }
        self.render_and_present((slot, image), time, screenshot)?;
        if alone {
            self.drain()?;
        }
        self.count_frame(now, wall_dt);
        if last {
            self.last_screenshot = false;
            self.quit = true;
        }
        if self.quit {
            self.drain()?;
            return Ok(false);
        }
        Ok(true)
    }

    /// The surface's size, or None while nothing of the window can be seen.
    fn shown_extent(&mut self) -> Result<Option<vk::Extent2D>> {
        let live = opened(&mut self.live)?;
        let size = live.window.inner_size();
        let extent = live.surface.extent(vk::Extent2D {
            width: size.width,
            height: size.height,
        })?;
        // Minimised (0 x 0 on some window systems, _NET_WM_STATE_HIDDEN on
        // X11) or fully covered: nothing would be seen, so nothing is
        // rendered, and the swapchain is remade when the window shows again.
        let hidden =
            self.occluded || live.window.is_minimized() == Some(true) || extent.width == 0 || extent.height == 0;
        if hidden != self.hidden {
            self.hidden = hidden;
            self.swapchain_dirty |= !hidden;
            log::info!(
                "window {}",
                if hidden { "hidden: not rendering" } else { "shown again" }
            );
        }
        Ok((!hidden).then_some(extent))
    }

    /// A new swapchain at `extent` (or what the surface allows), and the
    /// renderer rebuilt at its size when that changed.
    fn remake_swapchain(&mut self, extent: vk::Extent2D) -> Result<()> {
        self.drain()?;
        let live = opened(&mut self.live)?;
        let desc = SwapchainDesc {
            extent,
            vsync: self.options.vsync,
        };
        let new = Swapchain::new(&live.device, &live.surface, &desc, Some(&live.swapchain))?;
        live.swapchain = new;
        // The surface has the last word on the size.
        let extent = live.swapchain.extent;
        self.scene.render.width = extent.width;
        self.scene.render.height = extent.height;
        if live.swapchain.format != live.present.format {
            live.present = PresentPass::new(&live.device, live.swapchain.format)?;
            live.present.set_source(live.renderer.main_color().0);
        }
        live.present.set_swapchain(&live.swapchain)?;
        let (_, w, h) = live.renderer.main_color();
        let k = self.scene.render.ssaa;
        self.rebuild |= (w, h) != (extent.width * k, extent.height * k);
        self.swapchain_dirty = false;
        log::info!("swapchain remade at {}x{}", extent.width, extent.height);
        Ok(())
    }

    /// Poses the scene for this frame: the animation at its time (frame i of
    /// an unpaused session at time + i / fps) and the user's camera on top.
    /// Returns the time and the wall-clock seconds since the last present.
    fn pose_scene(&mut self, now: Instant) -> (f64, f64) {
        let wall_dt = self.last_present.map_or(0.0, |t| (now - t).as_secs_f64());
        let dt = self.options.fps.map_or(wall_dt, |f| 1.0 / f);
        let time = match self.options.fps {
            Some(f) => self.job.time + self.anim_steps as f64 / f,
            None => self.job.time + self.anim_seconds,
        };
        // The scene's own camera each frame (the user's, if any, goes on top),
        // so R gives back its target and up as well as its eye.
        self.scene.camera = self.scene_camera;
        self.scene.set_time(time);
        let diagonal = {
            let b = self.scene.bounds();
            (b.max - b.min).length().max(1e-6)
        };
        let pose = self.scene_pose();
        self.controls.fly(dt, pose, diagonal);
        if let Some(p) = self.controls.camera {
            self.scene.camera.eye = p.eye;
            self.scene.camera.target = p.target;
            self.scene.camera.up = p.up;
        }
        (time, wall_dt)
    }

    /// Submits the renderer's frame and the present pass into swapchain
    /// image `image` (frame slot `slot`), with its screenshot if asked.
    fn render_and_present(
        &mut self,
        (slot, image): (usize, u32),
        time: f64,
        screenshot: Option<PathBuf>,
    ) -> Result<()> {
        let overlay_text = self.overlay.then(|| self.overlay_text(time));
        let live = opened(&mut self.live)?;
        live.renderer.submit(&self.scene)?;
        let waits = [(live.acquired[slot].raw, vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)];
        let signals = [live.swapchain.rendered[image as usize].raw];
        let sync = SubmitSync {
            wait: &waits,
            signal: &signals,
        };
        let shoot = screenshot.is_some() && live.swapchain.readable;
        if screenshot.is_some() && !shoot {
            return Err(Error::NoDevice(
                "this window's images cannot be copied back for a screenshot".into(),
            ));
        }
        let ssaa = self.scene.render.ssaa;
        let display = self.scene.render.display;
        let ((), serial) = live
            .device
            .submit_synced(&format!("present frame {}", self.frame), sync, |cmd| {
                live.present.record(
                    cmd,
                    slot,
                    &live.swapchain,
                    image,
                    ssaa,
                    &display,
                    overlay_text.as_ref(),
                    shoot,
                )
            })?;
        if !live.swapchain.present(image)? {
            self.swapchain_dirty = true;
        }
        self.in_flight.push_back(InFlight {
            slot,
            present: serial,
            screenshot,
        });
        self.max_in_flight = self.max_in_flight.max(self.in_flight.len());
        self.shot_request = None;
        Ok(())
    }

    /// Frame times, the animation clock and the title, after a present.
    fn count_frame(&mut self, now: Instant, wall_dt: f64) {
        if let Some(t) = self.last_present {
            let ms = (now - t).as_secs_f64() * 1e3;
            self.frame_times.push_back(ms);
            self.all_frame_ms.push(ms);
            if self.frame_times.len() > FRAME_TIME_WINDOW {
                self.frame_times.pop_front();
            }
        }
        self.last_present = Some(now);
        if !self.paused {
            self.anim_steps += 1;
            self.anim_seconds += wall_dt;
        }
        self.frame += 1;
        self.title = self.title_text();
        if let Some(live) = &self.live {
            live.window.set_title(&self.title);
        }
    }

    /// A new renderer for the current settings; on a refusal (a size or
    /// strategy the device cannot do) the old settings come back.
    fn rebuild_renderer(&mut self) -> Result<()> {
        self.rebuild = false;
        let live = opened(&mut self.live)?;
        match Renderer::with_output(&live.device, &self.scene, Output::Sampled) {
            Ok(r) => live.renderer = r,
            Err(e @ (Error::BadInput(_) | Error::Scene(_))) => {
                log::warn!("cannot switch to these settings: {e}");
                let before = &live.built;
                let r = &mut self.scene.render;
                (r.strategy, r.lookup, r.bounces) = (before.strategy, before.lookup, before.bounces);
                (r.cube_size, r.cube_auto) = (before.cube_size, before.cube_auto);
                live.renderer = Renderer::with_output(&live.device, &self.scene, Output::Sampled)?;
            }
            Err(e) => return Err(e),
        }
        live.built = self.scene.render.clone();
        live.present.set_source(live.renderer.main_color().0);
        self.last_frame = None;
        Ok(())
    }

    fn mean_frame_ms(&self) -> Option<f64> {
        (!self.frame_times.is_empty()).then(|| self.frame_times.iter().sum::<f64>() / self.frame_times.len() as f64)
    }

    /// The settings as the title and overlay show them.
    fn settings_text(&self) -> Vec<String> {
        let r = &self.scene.render;
        let strategy = self.live.as_ref().map_or(r.strategy, |l| l.renderer.strategy());
        let update = self
            .scene
            .reflectors()
            .next()
            .map_or("-".into(), |i| update_name(self.scene.objects[i].probe_update.mode));
        vec![
            format!("strategy {}", strategy.name()),
            format!("lookup {}", r.lookup.name()),
            format!("bounces {}", r.bounces),
            if r.cube_auto {
                "cube auto".into()
            } else {
                format!("cube {}", r.cube_size)
            },
            format!("skipping {}", if r.no_skip { "off" } else { "on" }),
            format!("update {update}"),
        ]
    }

    /// FPS and GPU figures of the last retired frame, as short phrases.
    fn cost_text(&self) -> (String, String, String) {
        let fps = match self.mean_frame_ms() {
            Some(ms) => format!("{:.1} fps, frame {ms:.1} ms", 1e3 / ms),
            None => "- fps".into(),
        };
        let Some(f) = &self.last_frame else {
            return (fps, "gpu -".into(), "faces -".into());
        };
        let t = &f.timing;
        let rounds: Vec<String> = t.round_gpu_ms.iter().map(|ms| format!("{ms:.2}")).collect();
        let gpu = match t.gpu_ms {
            Some(g) => format!(
                "gpu {g:.2} ms: probes {:.2} ms (rounds {}), main {:.2} ms",
                // An empty sum of f64 is -0.0.
                t.round_gpu_ms.iter().sum::<f64>() + 0.0,
                if rounds.is_empty() {
                    "none".into()
                } else {
                    rounds.join(" ")
                },
                t.main_gpu_ms.unwrap_or(0.0)
            ),
            None => "gpu not timed".into(),
        };
        let w = &f.work;
        let faces = format!(
            "faces {} rendered, {} skipped, draws {} ({} culled), cpu {:.1} ms",
            w.faces_rendered, w.faces_skipped, w.draws_issued, w.draws_culled, t.cpu_ms
        );
        (fps, gpu, faces)
    }

    /// The scene's file name, as the title and overlay show it.
    fn scene_name(&self) -> String {
        self.job
            .scene
            .file_name()
            .map_or("".into(), |n| n.to_string_lossy().into_owned())
    }

    fn title_text(&self) -> String {
        let name = self.scene_name();
        let (fps, gpu, faces) = self.cost_text();
        format!(
            "cubeflect view {name}: {fps}; {gpu}; {faces}; {}{}",
            self.settings_text().join(", "),
            if self.paused { ", paused" } else { "" }
        )
    }

    fn overlay_text(&self, time: f64) -> OverlayText {
        let r = &self.scene.render;
        let name = self.scene_name();
        let (fps, gpu, faces) = self.cost_text();
        let s = self.settings_text();
        let width = self.live.as_ref().map_or(r.width, |l| l.swapchain.extent.width);
        OverlayText {
            lines: vec![
                format!(
                    "{name} {}x{} ssaa {}  t {time:.2} s{}",
                    r.width,
                    r.height,
                    r.ssaa,
                    if self.paused { " (paused)" } else { "" }
                ),
                fps,
                gpu,
                faces,
                format!("[M] {}  [L] {}  [Up/Dn] {}  [Lt/Rt] {}", s[0], s[1], s[2], s[3]),
                format!("[K] {}  [U] {}  [P] shot  [R] camera  [F1] hide", s[4], s[5]),
            ],
            scale: OverlayText::scale_for(width),
        }
    }
}
