//! Compiles every `glsl/*.comp` kernel (and the viewer's `glsl/*.vert`, `*.frag`) to
//! SPIR-V with shaderc at build time.
//!
//! First writes `kernel_ids.glsl` (specialization-constant ids, enumerated values and
//! bindings) into `OUT_DIR` from src/render/kernels/ids.rs, the table the renderer uses.
//! Includes (`#include "ray.glsl"`) resolve against `glsl/`, then `OUT_DIR`; every file read is
//! recorded for `rerun-if-changed`. A compile error fails the build with the
//! compiler's file:line messages. The SPIR-V lands in `OUT_DIR` and is embedded
//! with `include_bytes!` by `src/shaders.rs`, so nothing is read at run time. A kernel
//! with a line `// variant SUFFIX = MACRO` is compiled a second time with `MACRO`
//! defined, to `NAME_SUFFIX.spv` (the bricked-volume kernels).

use std::fs;
use std::path::{Path, PathBuf};

#[path = "src/render/kernels/ids.rs"]
#[allow(dead_code)] // the ids the crate uses; build.rs needs only the tables
mod kernel_ids;

fn main() {
    let manifest = PathBuf::from(env("CARGO_MANIFEST_DIR"));
    let glsl_dir = manifest.join("glsl");
    let out_dir = PathBuf::from(env("OUT_DIR"));
    println!("cargo:rerun-if-changed={}", glsl_dir.display());
    println!(
        "cargo:rerun-if-changed={}",
        manifest.join("src/render/kernels/ids.rs").display()
    );
    #[cfg(feature = "capi")]
    write_c_header(&manifest, &out_dir);
    let header = out_dir.join("kernel_ids.glsl");
    fs::write(&header, kernel_ids::glsl_header())
        .unwrap_or_else(|e| panic!("writing {}: {e}", header.display()));

    let mut entries: Vec<PathBuf> = fs::read_dir(&glsl_dir)
        .unwrap_or_else(|e| panic!("reading {}: {e}", glsl_dir.display()))
        .map(|entry| entry.expect("listing glsl/").path())
        .collect();
    entries.sort();
    for path in &entries {
        println!("cargo:rerun-if-changed={}", path.display());
    }

    let compiler = shaderc::Compiler::new().expect("initialising shaderc");
    let mut failures = Vec::new();
    for path in entries.iter().filter(|p| shader_kind(p).is_some()) {
        let source = match fs::read_to_string(path) {
            Ok(source) => source,
            Err(e) => {
                failures.push(format!("{}: {e}", path.display()));
                continue;
            }
        };
        let plain = std::iter::once(None);
        for variant in plain.chain(variants(&source).map(Some)) {
            if let Err(message) = compile(&compiler, &glsl_dir, path, &source, variant, &out_dir) {
                failures.push(message);
            }
        }
    }
    if !failures.is_empty() {
        for message in &failures {
            for line in message.lines() {
                println!("cargo:warning={line}");
            }
        }
        panic!("GLSL compilation failed:\n{}", failures.join("\n"));
    }
}

/// The stage of a kernel (`*.comp`) or of the viewer's own shaders (`*.vert`, `*.frag`).
fn shader_kind(path: &Path) -> Option<shaderc::ShaderKind> {
    match path.extension()?.to_str()? {
        "comp" => Some(shaderc::ShaderKind::Compute),
        "vert" => Some(shaderc::ShaderKind::Vertex),
        "frag" => Some(shaderc::ShaderKind::Fragment),
        _ => None,
    }
}

/// The `// variant SUFFIX = MACRO` lines of a kernel: (suffix, macro).
fn variants(source: &str) -> impl Iterator<Item = (&str, &str)> {
    source.lines().filter_map(|line| {
        let rest = line.trim().strip_prefix("// variant ")?;
        let (suffix, define) = rest.split_once('=')?;
        let define = define.split_whitespace().next()?;
        Some((suffix.trim(), define))
    })
}

fn env(name: &str) -> String {
    std::env::var(name).unwrap_or_else(|_| panic!("{name} is not set"))
}

fn compile(
    compiler: &shaderc::Compiler,
    glsl_dir: &Path,
    path: &Path,
    source: &str,
    variant: Option<(&str, &str)>,
    out_dir: &Path,
) -> Result<(), String> {
    let mut options = shaderc::CompileOptions::new().ok_or("shaderc options")?;
    if let Some((_, define)) = variant {
        options.add_macro_definition(define, Some("1"));
    }
    options.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_1 as u32,
    );
    options.set_target_spirv(shaderc::SpirvVersion::V1_3);
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    let include_roots = [glsl_dir.to_path_buf(), out_dir.to_path_buf()];
    options.set_include_callback(move |requested, _kind, requesting, _depth| {
        let base = Path::new(requesting).parent().map(Path::to_path_buf);
        let candidates = std::iter::once(base.map(|b| b.join(requested)))
            .chain(include_roots.iter().map(|root| Some(root.join(requested))));
        for candidate in candidates.flatten() {
            if let Ok(content) = fs::read_to_string(&candidate) {
                println!("cargo:rerun-if-changed={}", candidate.display());
                return Ok(shaderc::ResolvedInclude {
                    resolved_name: candidate.display().to_string(),
                    content,
                });
            }
        }
        Err(format!(
            "include \"{requested}\" not found (from {requesting})"
        ))
    });
    let name = path.display().to_string();
    let artifact = compiler
        .compile_into_spirv(
            source,
            shader_kind(path).ok_or("not a shader")?,
            &name,
            "main",
            Some(&options),
        )
        .map_err(|e| match variant {
            Some((suffix, _)) => format!("{suffix} variant: {e}"),
            None => e.to_string(),
        })?;
    if artifact.get_num_warnings() > 0 {
        for line in artifact.get_warning_messages().lines() {
            println!("cargo:warning={line}");
        }
    }
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .ok_or("bad kernel file name")?;
    let stem = match variant {
        Some((suffix, _)) => format!("{stem}_{suffix}"),
        None => stem.to_owned(),
    };
    // Kernels are `NAME.spv`; the viewer's stages keep their extension (`NAME.vert.spv`).
    let out = match path.extension().and_then(|e| e.to_str()) {
        Some("comp") | None => out_dir.join(format!("{stem}.spv")),
        Some(ext) => out_dir.join(format!("{stem}.{ext}.spv")),
    };
    fs::write(&out, artifact.as_binary_u8()).map_err(|e| format!("{}: {e}", out.display()))
}

/// `OUT_DIR/isocast.h`: the C API's header, generated from `src/capi/` by cbindgen
/// (`tests/capi.rs` checks the committed `include/isocast.h` against it).
#[cfg(feature = "capi")]
fn write_c_header(manifest: &Path, out_dir: &Path) {
    let capi = manifest.join("src/capi");
    println!("cargo:rerun-if-changed={}", capi.display());
    let vulkan_types = [
        "VkInstance",
        "VkPhysicalDevice",
        "VkDevice",
        "VkCommandBuffer",
        "VkImageView",
        "VkSemaphore",
    ];
    let config = cbindgen::Config {
        language: cbindgen::Language::C,
        header: Some(
            "/* isocast's C API, generated from src/capi/ by cbindgen (build.rs): do not edit.\n \
             * Status codes, last error, handles and threads: see src/capi/mod.rs and the README. */"
                .into(),
        ),
        include_guard: Some("ISOCAST_H".into()),
        cpp_compat: true,
        no_includes: true,
        sys_includes: vec!["stdint.h".into(), "vulkan/vulkan.h".into()],
        documentation: true,
        style: cbindgen::Style::Both,
        export: cbindgen::ExportConfig {
            exclude: vulkan_types.iter().map(|s| s.to_string()).collect(),
            ..Default::default()
        },
        ..Default::default()
    };
    let header = out_dir.join("isocast.h");
    cbindgen::Builder::new()
        .with_config(config)
        .with_src(capi.join("mod.rs"))
        .generate()
        .unwrap_or_else(|e| panic!("generating the C header: {e}"))
        .write_to_file(&header);
}
