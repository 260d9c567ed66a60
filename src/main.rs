//! The `cubeflect` command line: parses arguments, calls the library, and maps
//! errors to exit codes (0 success, 2 bad input or usage, 1 anything else).

use clap::{Args, Parser, Subcommand};
use cubeflect::scene::{Lookup, RenderOverrides, Strategy};
use cubeflect::vk::{Device, DeviceOptions};
use cubeflect::{Error, Job, Sequence};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "cubeflect", version, about = "Dynamic cubemap reflections on Vulkan")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file to a PNG, or an animation to numbered PNGs and a GIF.
    Render(RenderArgs),
    /// Ray-trace the scene (exact mirror reflections) for comparison.
    Reference(ReferenceArgs),
    /// Compare two images: RMSE, PSNR (dB), SSIM and FLIP, over everything or a mask.
    Compare(CompareArgs),
    /// Run time against error: sweep cube size, strategy, lookup and bounces,
    /// time each on the GPU and measure it against the ray-traced reference.
    Bench(BenchArgs),
    /// What each frame costs, pass by pass: GPU time of every probe face (or
    /// probe pass), round and the main pass (its sky included); CPU time; work skipped.
    Profile(ProfileArgs),
    /// Show the Vulkan device in use, its driver and the limits that matter here.
    Info(InfoArgs),
    /// Fly around the scene in a window and switch techniques live, with the
    /// costs on screen (keys: README, or the overlay).
    View(ViewArgs),
}

/// The scene and the flags that override its `[render]` keys (render, profile).
#[derive(Args)]
struct SceneArgs {
    /// The scene (.toml).
    scene: PathBuf,
    #[arg(long, allow_negative_numbers = true)]
    width: Option<i64>,
    #[arg(long, allow_negative_numbers = true)]
    height: Option<i64>,
    /// Supersampling: render k*width x k*height and box-filter down.
    #[arg(long, allow_negative_numbers = true)]
    ssaa: Option<i64>,
    /// Per-face resolution of every probe, or "auto": each probe sized from
    /// its reflector's size on screen (16 to 256).
    #[arg(long, allow_negative_numbers = true, value_name = "N|auto", value_parser = cube_arg)]
    cube_size: Option<CubeArg>,
    /// Mirror bounces, 0..=32: 0 = environment mapping, k = k levels of mirror-in-mirror.
    #[arg(long, allow_negative_numbers = true)]
    bounces: Option<i64>,
    /// How probes are rendered: multiview, layered or per-face.
    #[arg(long)]
    strategy: Option<String>,
    /// How mirrors sample their probe: infinite, box, distance, or trace.
    #[arg(long)]
    lookup: Option<String>,
    /// Stop the bounce rounds once a round changes no probe texel by more than EPS.
    #[arg(long, value_name = "EPS", allow_negative_numbers = true)]
    converge: Option<f64>,
    /// Planar probes' image side relative to the supersampled output (0 to 4, default 1).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    planar_scale: Option<f64>,
    /// Lookup "hybrid": trace where a probe texel is wider than this many
    /// supersampled pixels at what the ray meets and the probe changes
    /// within it (0: never; default 1.5).
    #[arg(long, value_name = "PIXELS", allow_negative_numbers = true)]
    texel_pixels: Option<f64>,
    /// The instant to render, in seconds (with --frames: the first frame's).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    time: f64,
    /// Render everything: no culling, no probes kept from an earlier frame
    /// (the picture every skip is checked against).
    #[arg(long)]
    no_skip: bool,
    /// Lookup "hybrid": trace the rays the probes cannot answer in the main
    /// pass itself instead of in a trace pass of their own.
    #[arg(long)]
    trace_in_place: bool,
    /// Draw every mesh at full detail: no coarser level for objects whose
    /// detail a texel (a pixel) cannot show.
    #[arg(long)]
    no_lod: bool,
    /// No mirror traces its own mesh first, whatever its `[object.probe]
    /// self` says: concave mirrors without their self-reflection.
    #[arg(long)]
    no_self: bool,
    /// Render at most N probe faces a frame, the ones that matter most; the
    /// others keep their last image (the scene's `probe_budget`).
    #[arg(long, value_name = "N")]
    probe_budget: Option<i64>,
    #[command(flatten)]
    display: DisplayArgs,
    /// Turn on VK_LAYER_KHRONOS_validation; any message fails the command
    /// (also CUBEFLECT_VALIDATE=1).
    #[arg(long)]
    validate: bool,
}

/// What an 8-bit output (PNG, GIF, the window) makes of the linear picture;
/// an `.exr` output is the linear picture and takes neither.
#[derive(Args)]
struct DisplayArgs {
    /// Stops: the picture is scaled by 2^STOPS before the tone map (the
    /// scene's `exposure`, default 0).
    #[arg(long, value_name = "STOPS", allow_negative_numbers = true)]
    exposure: Option<f64>,
    /// clamp (the default: clamp to [0, 1]) or aces (filmic) before sRGB
    /// (the scene's `tonemap`).
    #[arg(long, value_name = "CURVE")]
    tonemap: Option<String>,
}

#[derive(Debug, Clone, Copy)]
enum CubeArg {
    Size(i64),
    Auto,
}

fn cube_arg(s: &str) -> Result<CubeArg, String> {
    match s {
        "auto" => Ok(CubeArg::Auto),
        _ => s
            .parse()
            .map(CubeArg::Size)
            .map_err(|_| format!("expected a size in texels or \"auto\", got {s:?}")),
    }
}

impl SceneArgs {
    fn job(self) -> Job {
        Job {
            overrides: RenderOverrides {
                width: self.width,
                height: self.height,
                ssaa: self.ssaa,
                cube_size: match self.cube_size {
                    Some(CubeArg::Size(n)) => Some(n),
                    _ => None,
                },
                cube_auto: matches!(self.cube_size, Some(CubeArg::Auto)),
                bounces: self.bounces,
                strategy: self.strategy,
                lookup: self.lookup,
                converge: self.converge,
                planar_scale: self.planar_scale,
                texel_pixels: self.texel_pixels,
                no_skip: self.no_skip,
                trace_in_place: self.trace_in_place,
                no_lod: self.no_lod,
                no_self: self.no_self,
                probe_budget: self.probe_budget,
                exposure: self.display.exposure,
                tonemap: self.display.tonemap,
            },
            validation: validation(self.validate),
            time: self.time,
            scene: self.scene,
        }
    }
}

#[derive(Args)]
struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Output image (default: the scene's stem + .png, in the current
    /// folder): PNG, or OpenEXR (linear 32-bit float) when it ends in .exr.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write every probe's faces (a cube's six, a planar probe's one) and
    /// distances, where they are kept, as OpenEXR into this folder (see
    /// src/probe_dump.rs).
    #[arg(long, value_name = "DIR")]
    dump_probes: Option<PathBuf>,
    /// Render N frames (frame i at time + i / fps) into --out-dir and/or --gif.
    #[arg(long, value_name = "N")]
    frames: Option<u32>,
    /// Frames per second of a sequence.
    #[arg(long, default_value_t = 24.0, allow_negative_numbers = true)]
    fps: f64,
    /// Folder for frame_0000.png, frame_0001.png, ... (created if missing).
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Write --out-dir's frames as OpenEXR (linear 32-bit float, frame_0000.exr, ...) instead of PNG.
    #[arg(long)]
    exr: bool,
    /// Also write the frames as an animated GIF.
    #[arg(long)]
    gif: Option<PathBuf>,
    /// Frames of a sequence on the GPU at once: 2 records and encodes one frame
    /// while the other renders, 1 renders one frame at a time.
    #[arg(long, default_value_t = cubeflect::render::FRAMES_IN_FLIGHT)]
    frames_in_flight: usize,
}

#[derive(Args)]
struct ProfileArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Frames to profile (frame i at time + i / fps), two in flight.
    #[arg(long, default_value_t = 10)]
    frames: u32,
    #[arg(long, default_value_t = 24.0, allow_negative_numbers = true)]
    fps: f64,
    /// Write every frame's passes, timings and counts as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write a Chrome trace-event file (Perfetto, chrome://tracing).
    #[arg(long)]
    trace: Option<PathBuf>,
}

#[derive(Args)]
struct ReferenceArgs {
    scene: PathBuf,
    #[arg(long)]
    out: Option<PathBuf>,
    /// Samples per pixel, jittered and box-filtered.
    #[arg(long, default_value_t = 16)]
    spp: u32,
    /// How rays find what they hit: compute (a BVH walked in a compute
    /// shader, any device), ray-query (VK_KHR_ray_query) or rt-pipeline
    /// (VK_KHR_ray_tracing_pipeline).
    #[arg(long, default_value = "compute")]
    backend: String,
    #[arg(long, allow_negative_numbers = true)]
    bounces: Option<i64>,
    #[arg(long, allow_negative_numbers = true)]
    width: Option<i64>,
    #[arg(long, allow_negative_numbers = true)]
    height: Option<i64>,
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    time: f64,
    #[command(flatten)]
    display: DisplayArgs,
    #[arg(long)]
    validate: bool,
}

#[derive(Args)]
struct CompareArgs {
    a: PathBuf,
    b: PathBuf,
    /// Only pixels where this image is bright (> 127 in any channel) count.
    #[arg(long)]
    mask: Option<PathBuf>,
    /// Write a heat map of the difference (white at 0.25 or more).
    #[arg(long)]
    diff: Option<PathBuf>,
    /// Print JSON instead of a line of text.
    #[arg(long)]
    json: bool,
    /// Score linear values even where both files are 8-bit (decoded from
    /// sRGB); a float file (.exr, .hdr) is always scored linear.
    #[arg(long)]
    linear: bool,
}

#[derive(Args)]
struct BenchArgs {
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
    /// Write every row as JSON, and next to it each reference's mask of
    /// mirror pixels (STEM.mask.SCENE.bBOUNCES.png).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Draw in-mirror error against run time, as .svg or .png.
    #[arg(long)]
    plot: Option<PathBuf>,
    #[arg(long, default_value_t = 320)]
    width: u32,
    #[arg(long, default_value_t = 240)]
    height: u32,
    /// Supersampling of every setting (the reference samples within each pixel).
    #[arg(long, default_value_t = 4)]
    ssaa: u32,
    /// The reference's samples per pixel.
    #[arg(long, default_value_t = 64)]
    spp: u32,
    /// Timed frames per setting, taken round-robin over the settings.
    #[arg(long, default_value_t = 15)]
    frames: u32,
    /// Untimed frames per setting before the timed ones.
    #[arg(long, default_value_t = 2)]
    warmup: u32,
    #[arg(long, value_delimiter = ',', default_value = "64,128,256")]
    cube_sizes: Vec<u32>,
    #[arg(long, value_delimiter = ',', default_value = "multiview")]
    strategies: Vec<String>,
    #[arg(long, value_delimiter = ',', default_value = "infinite,box,distance,hybrid,trace")]
    lookups: Vec<String>,
    #[arg(long, value_delimiter = ',', default_value = "1")]
    bounces: Vec<u32>,
    /// Give every mirror each of these roughnesses in turn (0 to 1; default:
    /// the scenes' own). Lookup "trace" sits out where it is above 0.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    roughness: Vec<f64>,
    /// Also time every setting with every skip off: what skipping buys.
    #[arg(long)]
    no_skip: bool,
    /// Also time every setting with every mesh at full detail: what levels
    /// of detail buy.
    #[arg(long)]
    no_lod: bool,
    /// Also time every probe setting with no mirror tracing itself: what
    /// self-reflection costs and buys (scenes with a concave mirror).
    #[arg(long)]
    no_self: bool,
    /// The staleness sweep instead: these probe budgets (faces a frame, 0:
    /// none), each over --staleness-frames frames of the moving scene,
    /// against the reference at each frame's time (the first lookup, cube
    /// size, strategy and bounce count).
    #[arg(long, value_delimiter = ',')]
    budgets: Vec<u32>,
    #[arg(long, default_value_t = 8)]
    staleness_frames: u32,
    /// Frames a second of the staleness sweep.
    #[arg(long, default_value_t = 12.0)]
    fps: f64,
    /// Score the pictures on their linear values (whole range) instead of
    /// their 8-bit sRGB encodings.
    #[arg(long)]
    linear: bool,
    #[arg(long)]
    validate: bool,
}

#[derive(Args)]
struct ViewArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// The window's inner size, and the picture's (default: the scene's
    /// width x height, after --width/--height).
    #[arg(long, value_name = "WxH", value_parser = size_arg)]
    size: Option<(u32, u32)>,
    /// Present as fast as frames come (MAILBOX or IMMEDIATE) instead of FIFO.
    #[arg(long)]
    no_vsync: bool,
    /// Quit after N frames.
    #[arg(long, value_name = "N")]
    frames: Option<u64>,
    /// Write the last presented image (read back from the swapchain) as PNG.
    #[arg(long, value_name = "FILE")]
    screenshot: Option<PathBuf>,
    /// Replay input events at given frames (see src/view/script.rs).
    #[arg(long, value_name = "FILE")]
    script: Option<PathBuf>,
    /// Start with the overlay hidden (F1 shows it).
    #[arg(long)]
    no_overlay: bool,
    /// Advance the animation 1/FPS s per frame (frame i shows --time + i/FPS)
    /// instead of following the clock: deterministic sessions.
    #[arg(long, value_name = "FPS", allow_negative_numbers = true)]
    fps: Option<f64>,
}

fn size_arg(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected WxH in pixels (e.g. 640x480), got {s:?}");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    Ok((w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?))
}

#[derive(Args)]
struct InfoArgs {
    #[arg(long)]
    validate: bool,
}

fn validation(flag: bool) -> bool {
    flag || cubeflect::validation_from_env()
}

fn run(command: Command) -> Result<(), Error> {
    match command {
        Command::Render(a) => render(a),
        Command::Reference(a) => reference(a),
        Command::Compare(a) => compare(a),
        Command::Bench(a) => bench(a),
        Command::Profile(a) => profile(a),
        Command::Info(a) => info(a),
        Command::View(a) => view(a),
    }
}

fn view(a: ViewArgs) -> Result<(), Error> {
    let script = a
        .script
        .as_deref()
        .map(cubeflect::view::script::Script::load)
        .transpose()?;
    let options = cubeflect::view::ViewOptions {
        size: a.size,
        vsync: !a.no_vsync,
        frames: a.frames,
        screenshot: a.screenshot,
        script,
        overlay: !a.no_overlay,
        fps: a.fps,
    };
    let report = cubeflect::view::run(&a.scene.job(), &options)?;
    log::info!(
        "presented {} frame(s) in {:.2} s: median {:.2} ms a frame ({:.1} fps), mean {:.2} ms; up to {} frame(s) in flight",
        report.frames,
        report.seconds,
        report.median_frame_ms,
        1e3 / report.median_frame_ms.max(1e-9),
        report.mean_frame_ms,
        report.max_in_flight
    );
    println!("{}", report.title);
    Ok(())
}

fn render(a: RenderArgs) -> Result<(), Error> {
    let job = a.scene.job();
    let report = match a.frames {
        None => {
            if a.out_dir.is_some() || a.gif.is_some() || a.exr {
                return Err(Error::BadInput(
                    "--out-dir, --gif and --exr go with --frames N (one frame: --out X.exr)".into(),
                ));
            }
            let out = a.out.unwrap_or_else(|| cubeflect::default_output(&job.scene));
            cubeflect::render_file(&job, &out, a.dump_probes.as_deref())?
        }
        Some(n) => {
            if a.out.is_some() {
                return Err(Error::BadInput(
                    "with --frames, name the outputs with --out-dir and/or --gif, not --out".into(),
                ));
            }
            if a.dump_probes.is_some() {
                return Err(Error::BadInput(
                    "--dump-probes goes with a single frame, not --frames".into(),
                ));
            }
            let seq = Sequence {
                frames: n,
                fps: a.fps,
                out_dir: a.out_dir,
                exr: a.exr,
                gif: a.gif,
                progress: std::io::stderr().is_terminal(),
                frames_in_flight: a.frames_in_flight,
            };
            cubeflect::render_sequence(&job, &seq)?
        }
    };
    log::info!("bounces: {}", report.rounds);
    let shown: Vec<String> = report.written.iter().take(3).map(|p| p.display().to_string()).collect();
    let more = report.written.len().saturating_sub(3);
    log::info!(
        "wrote {}{} ({} frame(s) of {}x{}, {} probe(s), {} face(s)) in {:.2} s",
        shown.join(", "),
        if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        },
        report.frames,
        report.width,
        report.height,
        report.probes,
        report.faces,
        report.seconds
    );
    Ok(())
}

fn reference(a: ReferenceArgs) -> Result<(), Error> {
    let job = Job {
        overrides: RenderOverrides {
            width: a.width,
            height: a.height,
            bounces: a.bounces,
            exposure: a.display.exposure,
            tonemap: a.display.tonemap,
            ..Default::default()
        },
        validation: validation(a.validate),
        time: a.time,
        scene: a.scene,
    };
    let out = a.out.unwrap_or_else(|| {
        let stem = job
            .scene
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        PathBuf::from(format!("{stem}_reference.png"))
    });
    let backend = cubeflect::reference::Backend::parse(&a.backend).ok_or_else(|| {
        Error::BadInput(format!(
            "--backend: unknown \"{}\", expected one of {}",
            a.backend,
            cubeflect::reference::Backend::NAMES.join(", ")
        ))
    })?;
    let report = cubeflect::reference_file(&job, &out, a.spp, backend)?;
    log::info!("{}", report.rounds);
    log::info!(
        "wrote {} ({}x{}) in {:.2} s",
        out.display(),
        report.width,
        report.height,
        report.seconds
    );
    Ok(())
}

fn compare(a: CompareArgs) -> Result<(), Error> {
    let m = cubeflect::compare_files(&a.a, &a.b, a.mask.as_deref(), a.diff.as_deref(), a.linear)?;
    if a.json {
        println!("{}", m.to_json());
    } else {
        println!(
            "rmse {:.6}  psnr {:.2} dB  ssim {:.4}  flip {:.4}  ({} pixels, {})",
            m.rmse,
            m.psnr,
            m.ssim,
            m.flip,
            m.pixels,
            m.space.name()
        );
    }
    Ok(())
}

/// Refuses a list flag naming anything not in `known`.
fn check_names(names: &[String], what: &str, known: &[&str]) -> Result<(), Error> {
    match names.iter().find(|n| !known.contains(&n.as_str())) {
        Some(n) => Err(Error::BadInput(format!(
            "--{what}: unknown \"{n}\", expected some of {}",
            known.join(", ")
        ))),
        None => Ok(()),
    }
}

fn bench(a: BenchArgs) -> Result<(), Error> {
    check_names(&a.strategies, "strategies", Strategy::NAMES)?;
    check_names(&a.lookups, "lookups", Lookup::NAMES)?;
    if let Some(&b) = a.cube_sizes.iter().find(|&&c| c == 0 || c > 16384) {
        return Err(Error::BadInput(format!("--cube-sizes: {b} is not between 1 and 16384")));
    }
    if let Some(&r) = a.roughness.iter().find(|&&r| !(0.0..=1.0).contains(&r)) {
        return Err(Error::BadInput(format!("--roughness: {r} is not between 0 and 1")));
    }
    if let Some(&b) = a.bounces.iter().find(|&&b| b > 32) {
        return Err(Error::BadInput(format!("--bounces: {b} is above 32")));
    }
    for (flag, path) in [("--json", &a.json), ("--plot", &a.plot)] {
        if let Some(p) = path {
            cubeflect::check_output_path(flag, p)?;
        }
    }
    let plot_png = match a.plot.as_ref().and_then(|p| p.extension()).and_then(|e| e.to_str()) {
        None if a.plot.is_none() => false,
        Some("svg") => false,
        Some("png") => true,
        _ => return Err(Error::BadInput("--plot: the file must end in .svg or .png".into())),
    };
    if !(1..=cubeflect::scene::MAX_SSAA).contains(&a.ssaa) {
        return Err(Error::BadInput(format!(
            "--ssaa must be between 1 and {}, got {}",
            cubeflect::scene::MAX_SSAA,
            a.ssaa
        )));
    }
    let opts = cubeflect::bench::BenchOptions {
        scenes: a.scenes,
        width: a.width,
        height: a.height,
        ssaa: a.ssaa,
        spp: a.spp,
        frames: a.frames,
        warmup: a.warmup,
        cube_sizes: a.cube_sizes,
        strategies: a.strategies.iter().filter_map(|s| Strategy::parse(s)).collect(),
        lookups: a.lookups.iter().filter_map(|s| Lookup::parse(s)).collect(),
        bounces: a.bounces,
        roughness: a.roughness,
        no_skip: a.no_skip,
        no_lod: a.no_lod,
        no_self: a.no_self,
        budgets: a.budgets,
        staleness_frames: a.staleness_frames,
        fps: a.fps,
        linear: a.linear,
        validation: validation(a.validate),
    };
    let report = cubeflect::bench::run(&opts, |line| log::info!("{line}"))?;
    print!("{}", report.table());
    if let Some(p) = &a.json {
        let stem = p
            .file_stem()
            .map_or("bench".into(), |s| s.to_string_lossy().into_owned());
        let prefix = format!("{stem}.mask.");
        let dir = p.parent().unwrap_or(std::path::Path::new(""));
        for r in &report.references {
            let mask = dir.join(format!("{prefix}{}.png", r.file_key()));
            cubeflect::output::write_png_atomic(&r.mask, &mask)?;
        }
        cubeflect::output::write_text_atomic(&format!("{:#}\n", report.to_json(&prefix)), p)?;
    }
    if let Some(p) = &a.plot {
        let what = |e: String| Error::BadInput(format!("--plot {}: {e}", p.display()));
        if plot_png {
            cubeflect::output::write_png_atomic(&report.png().map_err(what)?, p)?;
        } else {
            cubeflect::output::write_text_atomic(&report.svg().map_err(what)?, p)?;
        }
    }
    Ok(())
}

fn profile(a: ProfileArgs) -> Result<(), Error> {
    for (flag, path) in [("--json", &a.json), ("--trace", &a.trace)] {
        if let Some(p) = path {
            cubeflect::check_output_path(flag, p)?;
        }
    }
    let report = cubeflect::profile::profile(&a.scene.job(), a.frames, a.fps)?;
    print!("{}", report.table());
    if let Some(p) = &a.json {
        cubeflect::output::write_text_atomic(&format!("{:#}\n", report.to_json()), p)?;
    }
    if let Some(p) = &a.trace {
        cubeflect::output::write_text_atomic(&format!("{}\n", report.trace()), p)?;
    }
    Ok(())
}

fn info(a: InfoArgs) -> Result<(), Error> {
    let d = Device::new(&DeviceOptions {
        validation: validation(a.validate),
        ..Default::default()
    })?;
    for (k, v) in d.info.report() {
        println!("{k:>30}: {v}");
    }
    Device::close(d)
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info"))
        .format_timestamp(None)
        .init();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
        }
    }
}
