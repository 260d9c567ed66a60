//! The `cubeflect` command line: parses arguments, calls the library, and maps
//! errors to exit codes (0 success, 2 bad input or usage, 1 anything else).

use clap::{Parser, Subcommand};
use cubeflect::scene::RenderOverrides;
use cubeflect::vk::{Device, DeviceOptions};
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
    /// Render a scene file to a PNG.
    Render {
        /// The scene (.toml).
        scene: PathBuf,
        /// Output PNG (default: the scene's stem + .png, in the current folder).
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        width: Option<i64>,
        #[arg(long)]
        height: Option<i64>,
        /// Supersampling: render k*width x k*height and box-filter down.
        #[arg(long)]
        ssaa: Option<i64>,
        /// Per-face resolution of every probe.
        #[arg(long)]
        cube_size: Option<i64>,
        /// Mirror bounces: 0 = environment mapping, 1 = one level of reflection.
        #[arg(long)]
        bounces: Option<i64>,
        /// How probes are rendered: per-face.
        #[arg(long)]
        strategy: Option<String>,
        /// How mirrors sample their probe: infinite.
        #[arg(long)]
        lookup: Option<String>,
        /// Turn on VK_LAYER_KHRONOS_validation; any message fails the command
        /// (also CUBEFLECT_VALIDATE=1).
        #[arg(long)]
        validate: bool,
    },
    /// Show the Vulkan device in use, its driver and the limits that matter here.
    Info {
        #[arg(long)]
        validate: bool,
    },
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
    let result = match cli.command {
        Command::Render {
            scene,
            out,
            width,
            height,
            ssaa,
            cube_size,
            bounces,
            strategy,
            lookup,
            validate,
        } => {
            let overrides = RenderOverrides {
                width,
                height,
                ssaa,
                cube_size,
                bounces,
                strategy,
                lookup,
                converge: None,
            };
            let out = out.unwrap_or_else(|| cubeflect::default_output(&scene));
            cubeflect::render_file(&scene, &overrides, &out, validate || cubeflect::validation_from_env()).map(|r| {
                log::info!(
                    "wrote {} ({}x{}, {} probe(s), {} face(s)) in {:.2} s",
                    r.out.display(),
                    r.width,
                    r.height,
                    r.probes,
                    r.faces,
                    r.seconds
                );
            })
        }
        Command::Info { validate } => Device::new(&DeviceOptions {
            validation: validate || cubeflect::validation_from_env(),
        })
        .and_then(|d| {
            for (k, v) in d.info.report() {
                println!("{k:>30}: {v}");
            }
            d.check_validation()
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
        }
    }
}
