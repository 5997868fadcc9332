//! `shader`: shader code (WGSL, GLSL, GLSL ES, HLSL) of a basis or a lobe mixture, from `sfr_shader`.

use sfr_core::Family;
use sfr_core::lobes::LobeKind;
use sfr_io::model::Model;
use sfr_shader::mixture::{MixtureSource, mixture_shader};
use sfr_shader::{BasisShader, Coefficients, Lang, Precision};
use std::path::Path;

/// The `shader` arguments.
pub struct ShaderArgs<'a> {
    pub family: Option<&'a str>,
    pub degree: Option<u32>,
    pub lang: &'a str,
    pub precision: &'a str,
    pub model: Option<&'a Path>,
    pub lobe: Option<&'a str>,
    pub components: Option<usize>,
    pub channels: usize,
    pub group: u32,
    pub binding: u32,
    pub gradient: bool,
    pub out: Option<&'a Path>,
}

/// The shader code on stdout, or written atomically to `--out` (then a one-line JSON summary on stdout).
pub fn shader_command(a: &ShaderArgs<'_>) -> Result<String, String> {
    let lang: Lang = a
        .lang
        .parse()
        .map_err(|e: sfr_shader::ShaderError| e.to_string())?;
    let precision: Precision = a
        .precision
        .parse()
        .map_err(|e: sfr_shader::ShaderError| e.to_string())?;
    if let Some(out) = a.out {
        crate::io::Inputs::new(a.model).check_output(out, "--out")?;
    }
    let family = a
        .family
        .map(|f| f.parse::<Family>().map_err(|e| e.to_string()))
        .transpose()?;
    let (code, what) = match (a.model, a.lobe) {
        (Some(_), Some(_)) => return Err("--model and --lobe exclude each other".into()),
        (Some(path), None) => match crate::io::read_model(path)? {
            Model::Basis(b) => {
                let fitted = b
                    .to_fitted()
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                let (f, d) = (fitted.basis().family(), fitted.basis().degree());
                if family.is_some_and(|x| x != f) || a.degree.is_some_and(|x| x != d) {
                    return Err(format!(
                        "{} is a {f} model of degree {d}; drop --family/--degree or match them",
                        path.display()
                    ));
                }
                let shader = BasisShader::new(f, d, lang, precision).map_err(|e| e.to_string())?;
                let code = shader
                    .reconstruct(&Coefficients::Baked(fitted.coefficients()))
                    .map_err(|e| e.to_string())?;
                (
                    with_gradient(code, &shader, a.gradient),
                    format!("{f} degree {d}, baked"),
                )
            }
            Model::Mixture(m) => {
                if a.gradient {
                    return Err("--gradient is for basis shaders, not mixtures".into());
                }
                if family.is_some() || a.degree.is_some() {
                    return Err(format!(
                        "{} is a mixture model: --family and --degree do not apply",
                        path.display()
                    ));
                }
                let code = mixture_shader(&MixtureSource::Baked(&m.mixture), lang, precision)
                    .map_err(|e| e.to_string())?;
                (code, format!("{} mixture, baked", m.mixture.kind))
            }
        },
        (None, Some(_)) if a.gradient => {
            return Err("--gradient is for basis shaders, not mixtures".into());
        }
        (None, Some(lobe)) => {
            let kind: LobeKind = lobe
                .parse()
                .map_err(|e: sfr_core::lobes::UnknownLobe| e.to_string())?;
            let components = a.components.ok_or("--components is required with --lobe")?;
            let source = MixtureSource::Uniform {
                kind,
                components,
                channels: a.channels,
                group: a.group,
                binding: a.binding,
            };
            let code = mixture_shader(&source, lang, precision).map_err(|e| e.to_string())?;
            (code, format!("{kind} mixture, uniform"))
        }
        (None, None) => {
            let family = family.ok_or("--family is required (or --model, or --lobe)")?;
            let degree = a
                .degree
                .or(family.fixed_degree())
                .ok_or_else(|| format!("--degree is required for '{family}'"))?;
            let shader =
                BasisShader::new(family, degree, lang, precision).map_err(|e| e.to_string())?;
            let code = shader
                .reconstruct(&Coefficients::Uniform {
                    channels: a.channels,
                    group: a.group,
                    binding: a.binding,
                })
                .map_err(|e| e.to_string())?;
            (
                with_gradient(code, &shader, a.gradient),
                format!("{family} degree {degree}, uniform"),
            )
        }
    };
    match a.out {
        None => Ok(code.trim_end().to_owned()),
        Some(out) => {
            crate::io::write_text(out, &code)?;
            serde_json::to_string(&serde_json::json!({
                "shader": out.display().to_string(),
                "what": what,
                "lang": lang.name(),
                "precision": precision.name(),
                "bytes": code.len(),
            }))
            .map_err(|e| format!("cannot write JSON: {e}"))
        }
    }
}

/// `code` followed by the shader's gradient function when `gradient` (`--gradient`).
fn with_gradient(mut code: String, shader: &BasisShader, gradient: bool) -> String {
    if gradient {
        code.push('\n');
        code.push_str(&shader.gradient_function());
    }
    code
}
