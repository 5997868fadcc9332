//! Every emitted GLSL 4.50, GLSL ES 3.00 and HLSL program compiles with glslangValidator (Debian's
//! `glslang-tools`): 79 programs x {f32, f16} x {evaluation, uniform reconstruction, baked reconstruction,
//! gradient} per language, and 18 lobe-mixture modules (6 kinds x {baked scalar, baked colour, uniform colour}), each
//! with an entry point calling it (GLSL and HLSL compute shaders, GLSL ES a fragment
//! shader). Without glslangValidator the test is skipped with a message, unless `SFR_REQUIRE_GLSLANG=1`
//! (CI) makes that a failure.

mod common;

use common::{KINDS, all_programs, module};
use sfr_shader::{BasisShader, Lang, Precision};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Whether glslangValidator runs; `Err` with the reason when it is required and missing.
fn glslang_available() -> bool {
    let ok = Command::new("glslangValidator")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        if std::env::var("SFR_REQUIRE_GLSLANG").as_deref() == Ok("1") {
            panic!(
                "SFR_REQUIRE_GLSLANG=1 but glslangValidator does not run: install Debian's glslang-tools"
            );
        }
        eprintln!(
            "skipping: glslangValidator not found (install glslang-tools; SFR_REQUIRE_GLSLANG=1 makes this fail)"
        );
    }
    ok
}

/// The arguments of one language: GLSL 4.50 compute for Vulkan (SPIR-V), GLSL ES 3.00 fragment, HLSL
/// compute with entry point `main`.
fn args(lang: Lang, file: &Path) -> Vec<String> {
    let f = file.display().to_string();
    let mut a: Vec<String> = match lang {
        Lang::Glsl => vec!["-V".into(), "-S".into(), "comp".into()],
        Lang::GlslEs => vec!["-S".into(), "frag".into()],
        Lang::Hlsl => vec![
            "-D".into(),
            "-V".into(),
            "-e".into(),
            "main".into(),
            "-S".into(),
            "comp".into(),
        ],
        Lang::Wgsl => unreachable!("WGSL goes through naga"),
    };
    if lang != Lang::GlslEs {
        // SPIR-V for Vulkan: the code generation runs too; GLSL ES is only compiled (no SPIR-V target)
        a.push("-o".into());
        a.push(format!("{f}.spv"));
    }
    a.push(f);
    a
}

fn check(lang: Lang) {
    if !glslang_available() {
        return;
    }
    let dir = std::env::temp_dir().join(format!(
        "sfr-shader-glslang-{}-{}",
        lang,
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let mut jobs: Vec<(String, PathBuf)> = Vec::new();
    let ext = if lang == Lang::Hlsl { "hlsl" } else { "glsl" };
    for (name, source) in common::mixture_modules(lang) {
        let path = dir.join(format!("mixture_{name}.{ext}"));
        std::fs::write(&path, source).unwrap();
        jobs.push((name, path));
    }
    for (family, degree) in all_programs() {
        for precision in Precision::ALL {
            let shader = BasisShader::new(family, degree, lang, precision).unwrap();
            for kind in KINDS {
                let name = format!("{}_{degree}_{precision}_{kind:?}", family.name());
                let path = dir.join(format!(
                    "{name}.{}",
                    if lang == Lang::Hlsl { "hlsl" } else { "glsl" }
                ));
                std::fs::write(&path, module(&shader, lang, precision, kind)).unwrap();
                jobs.push((name, path));
            }
        }
    }
    let failures: Vec<String> = std::thread::scope(|s| {
        let chunks: Vec<_> = jobs
            .chunks(jobs.len().div_ceil(2))
            .map(|chunk| {
                s.spawn(move || {
                    let mut bad = Vec::new();
                    for (name, path) in chunk {
                        let out = Command::new("glslangValidator")
                            .args(args(lang, path))
                            .output()
                            .unwrap();
                        if !out.status.success() {
                            bad.push(format!(
                                "{name}: {}{}\n{}",
                                String::from_utf8_lossy(&out.stdout),
                                String::from_utf8_lossy(&out.stderr),
                                std::fs::read_to_string(path).unwrap()
                            ));
                        }
                    }
                    bad
                })
            })
            .collect();
        chunks.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        failures.is_empty(),
        "{} of {} {lang} modules fail:\n{}",
        failures.len(),
        jobs.len(),
        failures[..failures.len().min(2)].join("\n")
    );
    eprintln!(
        "{} {lang} modules compile with glslangValidator",
        jobs.len()
    );
    assert_eq!(jobs.len(), 79 * 2 * 4 + 18);
}

#[test]
fn every_glsl_program_compiles() {
    check(Lang::Glsl);
}

#[test]
fn every_glsl_es_program_compiles() {
    check(Lang::GlslEs);
}

#[test]
fn every_hlsl_program_compiles() {
    check(Lang::Hlsl);
}
