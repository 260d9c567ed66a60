//! Compiles every shader in `glsl/` to SPIR-V in `OUT_DIR` with shaderc.
//! `#include "x.glsl"` resolves from `glsl/include/`; a compile error fails the
//! build with the compiler's own message.

use std::path::{Path, PathBuf};

#[allow(dead_code)]
mod bindings {
    include!("src/gpu_scene/bindings.rs");
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let glsl = root.join("glsl");
    let include_dir = glsl.join("include");
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    println!("cargo:rerun-if-changed={}", glsl.display());
    println!("cargo:rerun-if-changed={}", include_dir.display());
    println!("cargo:rerun-if-changed=src/gpu_scene/bindings.rs");

    let compiler = shaderc::Compiler::new().expect("shaderc compiler");
    let mut failures = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&glsl)
        .expect("read glsl/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    entries.sort();
    for path in entries.iter().chain(list(&include_dir).iter()) {
        println!("cargo:rerun-if-changed={}", path.display());
    }

    for path in &entries {
        let Some(kind) = shader_kind(path) else {
            continue;
        };
        let source = std::fs::read_to_string(path).expect("read shader source");
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let mut options = shaderc::CompileOptions::new().expect("shaderc options");
        // Vulkan 1.2 SPIR-V: probe shaders write gl_Layer (shaderOutputLayer).
        options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_2 as u32);
        options.set_target_spirv(shaderc::SpirvVersion::V1_5);
        options.set_optimization_level(shaderc::OptimizationLevel::Performance);
        options.set_generate_debug_info();
        for (name, value) in bindings::SHADER_DEFINES {
            options.add_macro_definition(name, Some(&value.to_string()));
        }
        let inc = include_dir.clone();
        options.set_include_callback(move |requested, _ty, _from, _depth| {
            let p = inc.join(requested);
            std::fs::read_to_string(&p)
                .map(|content| shaderc::ResolvedInclude {
                    resolved_name: p.display().to_string(),
                    content,
                })
                .map_err(|e| format!("cannot include {}: {e}", p.display()))
        });
        match compiler.compile_into_spirv(&source, kind, &path.display().to_string(), "main", Some(&options)) {
            Ok(artifact) => {
                if artifact.get_num_warnings() > 0 {
                    println!("cargo:warning={}", artifact.get_warning_messages().replace('\n', " | "));
                }
                let words = without_workgroup_size_builtin(artifact.as_binary());
                std::fs::write(out.join(format!("{name}.spv")), spirv_bytes(&words)).expect("write SPIR-V");
            }
            Err(e) => failures.push(format!("{name}:\n{e}")),
        }
    }
    if !failures.is_empty() {
        eprintln!("shader compilation failed:\n{}", failures.join("\n"));
        std::process::exit(1);
    }
}

/// glslang gives every compute shader a constant decorated with the
/// WorkgroupSize built-in beside its LocalSize execution mode, and the
/// validation layer's best practices warn about the built-in (deprecated by
/// SPIR-V 1.6). The decoration says nothing LocalSize does not (the constant
/// holds the same size, and the shaders never read gl_WorkGroupSize), so it is
/// dropped; the constant stays. Every other instruction is copied as it is.
fn without_workgroup_size_builtin(words: &[u32]) -> Vec<u32> {
    const OP_DECORATE: u32 = 71;
    const DECORATION_BUILT_IN: u32 = 11;
    const BUILT_IN_WORKGROUP_SIZE: u32 = 25;
    // The header is five words; then each instruction starts with its word
    // count (high half) and opcode (low half).
    let mut kept = words[..5].to_vec();
    let mut i = 5;
    while i < words.len() {
        let count = (words[i] >> 16) as usize;
        assert!(count > 0 && i + count <= words.len(), "malformed SPIR-V from shaderc");
        let instruction = &words[i..i + count];
        let workgroup_size = instruction[0] & 0xffff == OP_DECORATE
            && count == 4
            && instruction[2] == DECORATION_BUILT_IN
            && instruction[3] == BUILT_IN_WORKGROUP_SIZE;
        if !workgroup_size {
            kept.extend_from_slice(instruction);
        }
        i += count;
    }
    kept
}

fn spirv_bytes(words: &[u32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

fn list(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default()
}

fn shader_kind(path: &Path) -> Option<shaderc::ShaderKind> {
    match path.extension()?.to_str()? {
        "vert" => Some(shaderc::ShaderKind::Vertex),
        "frag" => Some(shaderc::ShaderKind::Fragment),
        "comp" => Some(shaderc::ShaderKind::Compute),
        "rgen" => Some(shaderc::ShaderKind::RayGeneration),
        "rchit" => Some(shaderc::ShaderKind::ClosestHit),
        "rmiss" => Some(shaderc::ShaderKind::Miss),
        _ => None,
    }
}
