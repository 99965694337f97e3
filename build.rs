//! Compiles every shader in `glsl/` to SPIR-V in OUT_DIR with `shaderc`.
//!
//! One file at a time, with the crate-relative path as the file name, so a GLSL
//! error reads `glsl/eye.frag:12: error: …`. `#include "x.glsl"` resolves inside
//! `glsl/`; warnings are errors; every source and include reruns the build when it
//! changes. `*.vert` and `*.frag` are stages; `*.glsl` are included pieces.

use std::path::{Path, PathBuf};

fn main() {
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let glsl = Path::new("glsl");
    println!("cargo:rerun-if-changed=glsl");

    let mut sources: Vec<PathBuf> =
        std::fs::read_dir(glsl).expect("glsl/ is readable").map(|e| e.expect("glsl/ entry").path()).collect();
    sources.sort();

    let compiler = shaderc::Compiler::new().expect("shaderc compiler");
    let mut failures = Vec::new();
    for path in &sources {
        println!("cargo:rerun-if-changed={}", path.display());
        let kind = match path.extension().and_then(|e| e.to_str()) {
            Some("vert") => shaderc::ShaderKind::Vertex,
            Some("frag") => shaderc::ShaderKind::Fragment,
            _ => continue,
        };
        match compile(&compiler, path, kind) {
            Ok(spirv) => {
                let name = format!("{}.spv", path.file_name().unwrap().to_string_lossy());
                std::fs::write(out_dir.join(name), spirv).expect("write SPIR-V to OUT_DIR");
            }
            Err(message) => failures.push(message),
        }
    }
    if !failures.is_empty() {
        for message in &failures {
            eprintln!("{}", message.trim_end());
        }
        eprintln!("{} shader(s) failed to compile", failures.len());
        std::process::exit(1);
    }
}

/// Compiles one stage; the error is shaderc's text, already `file:line: message`.
fn compile(compiler: &shaderc::Compiler, path: &Path, kind: shaderc::ShaderKind) -> Result<Vec<u8>, String> {
    let name = path.to_string_lossy().replace('\\', "/");
    let source = std::fs::read_to_string(path).map_err(|e| format!("{name}: {e}"))?;
    let mut options = shaderc::CompileOptions::new().map_err(|e| format!("{name}: {e}"))?;
    options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_0 as u32);
    options.set_source_language(shaderc::SourceLanguage::GLSL);
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    options.set_warnings_as_errors();
    options.set_include_callback(|requested, _kind, _from, _depth| {
        let include = Path::new("glsl").join(requested);
        let content = std::fs::read_to_string(&include)
            .map_err(|e| format!("cannot include \"{requested}\": {}: {e}", include.display()))?;
        Ok(shaderc::ResolvedInclude { resolved_name: include.to_string_lossy().replace('\\', "/"), content })
    });
    let artifact = compiler.compile_into_spirv(&source, kind, &name, "main", Some(&options)).map_err(|e| match e {
        shaderc::Error::CompilationError(_, text) => text,
        other => format!("{name}: {other}"),
    })?;
    if artifact.get_num_warnings() > 0 {
        return Err(artifact.get_warning_messages());
    }
    Ok(artifact.as_binary_u8().to_vec())
}
