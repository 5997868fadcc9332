//! Lobe mixtures as shader code: the density, the represented function (1 to 4 channels) and sampling of a
//! mixture of one lobe kind (`sfr_core::lobes`), with the components' parameters baked in as constants or read
//! from a uniform buffer laid out by [`mixture_uniforms`].
//!
//! The code is a template written once in a C-like form (`TEMPLATE`) around each lobe kind's density and
//! sampling, written in the neutral syntax of [`crate::program`] ([`pdf_snippet`], [`sample_snippet`]) so that
//! the tests run them on the CPU against `sfr_core::lobes`; unlike the bases it is not generated from exact
//! expressions. It computes in `f32` only
//! (exponentials of sharp lobes overflow `f16`).
//!
//! ```
//! use sfr_core::lobes::{Frame, Lobe, LobeKind};
//! use sfr_core::mixture::Mixture;
//! use sfr_shader::{Lang, Precision, mixture::{MixtureSource, mixture_shader}};
//! let lobe = Lobe::new(LobeKind::Vmf, Frame::from_axis([0.0, 0.0, 1.0]), [10.0, 10.0])?;
//! let m = Mixture::new(LobeKind::Vmf, vec![1.0], vec![lobe], 2.0)?;
//! let wgsl = mixture_shader(&MixtureSource::Baked(&m), Lang::Wgsl, Precision::F32)?;
//! assert!(wgsl.contains("fn sfr_mixture_sample(u: vec2<f32>) -> vec4<f32>"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::print::Style;
use crate::program::Stmt;
use crate::{CompileError, Compiled, Lang, Precision, ShaderError};
use sfr_core::lobes::LobeKind;
use sfr_core::mixture::Mixture;

/// `vec4`s per component in the data array.
pub const VEC4S_PER_COMPONENT: usize = 5;

/// Where the mixture's parameters come from.
#[derive(Clone, Copy, Debug)]
#[non_exhaustive]
pub enum MixtureSource<'a> {
    /// Baked in from a mixture (its colour's channels, or one: `scale · weight`).
    Baked(&'a Mixture),
    /// A uniform buffer `sfr_mixture_data` of `components · 5` `vec4`s, filled by [`mixture_uniforms`].
    Uniform {
        /// The lobe kind of every component.
        kind: LobeKind,
        /// Number of components (at least 1).
        components: usize,
        /// Channels of the value (1 to 4).
        channels: usize,
        /// WGSL bind group.
        group: u32,
        /// Binding (register) number.
        binding: u32,
    },
}

/// The data array of a mixture: per component five `vec4`s, `[axis, c]`, `[tangent, p]`, `[bitangent, q]`,
/// `amplitudes` (per channel: the colour's, or `scale · weight`), `[weight, cumulative weight, 0, 0]`, with `c`
/// the log of the lobe's normalization (`Lobe::ln_normalization`) and `[p, q]` its sharpness. The last
/// cumulative weight is 1.
///
/// ```
/// use sfr_core::lobes::{Frame, Lobe, LobeKind};
/// use sfr_core::mixture::Mixture;
/// let lobe = Lobe::new(LobeKind::Cosine, Frame::from_axis([0.0, 0.0, 1.0]), [4.0, 4.0])?;
/// let m = Mixture::new(LobeKind::Cosine, vec![1.0], vec![lobe], 3.0)?;
/// let data = sfr_shader::mixture::mixture_uniforms(&m);
/// assert_eq!(data.len(), 5);
/// assert_eq!(data[3][0], 3.0);
/// assert_eq!(data[4][1], 1.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn mixture_uniforms(m: &Mixture) -> Vec<[f32; 4]> {
    let channels = m.channels();
    let mut out = Vec::with_capacity(m.len() * VEC4S_PER_COMPONENT);
    let mut cumulative = 0.0f64;
    let last_positive = m.weights.iter().rposition(|&w| w > 0.0).unwrap_or(0);
    for (i, (lobe, &w)) in m.lobes.iter().zip(&m.weights).enumerate() {
        cumulative += w;
        let f = lobe.frame;
        let v = |a: [f64; 3], s: f64| [a[0] as f32, a[1] as f32, a[2] as f32, s as f32];
        out.push(v(f.axis, lobe.ln_normalization()));
        out.push(v(f.tangent, lobe.sharpness[0]));
        out.push(v(f.bitangent, lobe.sharpness[1]));
        let mut amp = [0.0f32; 4];
        match &m.colour {
            Some(c) => {
                for (a, v) in amp
                    .iter_mut()
                    .zip(&c.amplitudes[i * channels..(i + 1) * channels])
                {
                    *a = *v as f32;
                }
            }
            None => amp[0] = (m.scale * w) as f32,
        }
        out.push(amp);
        let cdf = if i >= last_positive { 1.0 } else { cumulative };
        out.push([w as f32, cdf as f32, 0.0, 0.0]);
    }
    out
}

/// The density of one lobe at local `x, y, z` (`s2 = x² + y²`, `c` the log-normalization, `[p, q]` the
/// sharpness), as in `sfr_core::lobes` (`ln cos θ` by `log(z)`; 0 below the horizon of hemispherical kinds),
/// in the neutral syntax of [`crate::program`]: output 0 is the density.
pub fn pdf_snippet(kind: LobeKind) -> &'static [Stmt] {
    match kind {
        // on the horizon z = 0 the density is exp(c) at exponent 0, else 0 (as `Lobe::pdf`)
        LobeKind::Cosine => &[
            Stmt::Let("v", "exp(c + p * log(max(z, 1e-30)))"),
            Stmt::Out(0, "ifpos(z, v, ifpos(-z, 0.0, ifpos(p, 0.0, exp(c))))"),
        ],
        LobeKind::CosineAniso => &[
            Stmt::Let(
                "e",
                "ifpos(s2, (p * x * x + q * y * y) / max(s2, 1e-30), p)",
            ),
            Stmt::Let("v", "exp(c + e * log(max(z, 1e-30)))"),
            Stmt::Out(0, "ifpos(z, v, ifpos(-z, 0.0, ifpos(e, 0.0, exp(c))))"),
        ],
        LobeKind::Beckmann => &[
            Stmt::Let("zz", "max(z, 1e-15)"),
            Stmt::Let("v", "exp(c - s2 / (zz * zz) / (p * p) - 3.0 * log(zz))"),
            Stmt::Out(0, "ifpos(z, v, 0.0)"),
        ],
        LobeKind::BeckmannAniso => &[
            Stmt::Let("zz", "max(z, 1e-15)"),
            Stmt::Let(
                "v",
                "exp(c - (p * x * x + q * y * y) / (zz * zz) - 3.0 * log(zz))",
            ),
            Stmt::Out(0, "ifpos(z, v, 0.0)"),
        ],
        LobeKind::Vmf => &[
            Stmt::Let("zm1", "ifpos(z, -s2 / (1.0 + z), z - 1.0)"),
            Stmt::Out(0, "exp(c + p * zm1)"),
        ],
        LobeKind::GaussianA => &[
            Stmt::Let("v", "z * exp(c - p * s2)"),
            Stmt::Out(0, "ifpos(z, v, 0.0)"),
        ],
    }
}

/// The names of [`pdf_snippet`]'s inputs.
pub const PDF_INPUTS: [&str; 7] = ["x", "y", "z", "s2", "c", "p", "q"];
/// The names of [`sample_snippet`]'s inputs.
pub const SAMPLE_INPUTS: [&str; 4] = ["u0", "u1", "p", "q"];
/// The names of [`sample_snippet`]'s outputs.
pub const SAMPLE_OUTPUTS: [&str; 4] = ["cp", "sp", "z", "st"];

/// Inversion sampling of one lobe from `u0, u1` in `[0, 1)` (sharpness `[p, q]`) into the outputs `cp, sp`
/// (the azimuth's cosine and sine) and `z, st` (`cos θ`, `sin θ`), as `Lobe::sample` (vMF and Gaussian A
/// below sharpness 1e-4 by their limit), in the neutral syntax of [`crate::program`].
pub fn sample_snippet(kind: LobeKind) -> &'static [Stmt] {
    match kind {
        LobeKind::Cosine => &[
            Stmt::Let("phi", "6.283185307179586 * u1"),
            Stmt::Let("a", "log(1.0 - u0) / (p + 1.0)"),
            Stmt::Let("zv", "exp(a)"),
            Stmt::Out(0, "cos(phi)"),
            Stmt::Out(1, "sin(phi)"),
            Stmt::Out(2, "zv"),
            Stmt::Out(3, "sqrt(max((1.0 - zv) * (1.0 + zv), 0.0))"),
        ],
        LobeKind::CosineAniso => &[
            Stmt::Let("psi", "6.283185307179586 * u1"),
            Stmt::Let("ax", "sqrt(q + 1.0) * cos(psi)"),
            Stmt::Let("ay", "sqrt(p + 1.0) * sin(psi)"),
            Stmt::Let("ar", "sqrt(ax * ax + ay * ay)"),
            Stmt::Let("cpv", "ax / ar"),
            Stmt::Let("spv", "ay / ar"),
            Stmt::Let("e", "p * cpv * cpv + q * spv * spv"),
            Stmt::Let("a", "log(1.0 - u0) / (e + 1.0)"),
            Stmt::Let("zv", "exp(a)"),
            Stmt::Out(0, "cpv"),
            Stmt::Out(1, "spv"),
            Stmt::Out(2, "zv"),
            Stmt::Out(3, "sqrt(max((1.0 - zv) * (1.0 + zv), 0.0))"),
        ],
        LobeKind::Beckmann => &[
            Stmt::Let("phi", "6.283185307179586 * u1"),
            Stmt::Let("t2", "-(p * p) * log(1.0 - u0)"),
            Stmt::Let("r", "sqrt(1.0 + t2)"),
            Stmt::Out(0, "cos(phi)"),
            Stmt::Out(1, "sin(phi)"),
            Stmt::Out(2, "1.0 / r"),
            Stmt::Out(3, "sqrt(t2) / r"),
        ],
        LobeKind::BeckmannAniso => &[
            Stmt::Let("psi", "6.283185307179586 * u1"),
            Stmt::Let("ax", "sqrt(q) * cos(psi)"),
            Stmt::Let("ay", "sqrt(p) * sin(psi)"),
            Stmt::Let("ar", "sqrt(ax * ax + ay * ay)"),
            Stmt::Let("cpv", "ax / ar"),
            Stmt::Let("spv", "ay / ar"),
            Stmt::Let("t2", "-log(1.0 - u0) / (p * cpv * cpv + q * spv * spv)"),
            Stmt::Let("r", "sqrt(1.0 + t2)"),
            Stmt::Out(0, "cpv"),
            Stmt::Out(1, "spv"),
            Stmt::Out(2, "1.0 / r"),
            Stmt::Out(3, "sqrt(t2) / r"),
        ],
        LobeKind::Vmf => &[
            Stmt::Let("phi", "6.283185307179586 * u1"),
            Stmt::Let(
                "tv",
                "clamp(-log(1.0 + u0 * (exp(-2.0 * p) - 1.0)) / max(p, 1e-30), 0.0, 2.0)",
            ),
            Stmt::Let("t", "ifpos(0.0001 - p, 2.0 * u0, tv)"),
            Stmt::Out(0, "cos(phi)"),
            Stmt::Out(1, "sin(phi)"),
            Stmt::Out(2, "1.0 - t"),
            Stmt::Out(3, "sqrt(max(t * (2.0 - t), 0.0))"),
        ],
        LobeKind::GaussianA => &[
            Stmt::Let("phi", "6.283185307179586 * u1"),
            Stmt::Let(
                "sv",
                "clamp(-log(1.0 + u0 * (exp(-p) - 1.0)) / max(p, 1e-30), 0.0, 1.0)",
            ),
            Stmt::Let("s2v", "ifpos(0.0001 - p, u0, sv)"),
            Stmt::Out(0, "cos(phi)"),
            Stmt::Out(1, "sin(phi)"),
            Stmt::Out(2, "sqrt(1.0 - s2v)"),
            Stmt::Out(3, "sqrt(s2v)"),
        ],
    }
}

/// [`pdf_snippet`] ready to run on the CPU (inputs [`PDF_INPUTS`]): the density the shader computes.
pub fn pdf_cpu(kind: LobeKind) -> Result<Compiled, CompileError> {
    crate::interpret::compile(&PDF_INPUTS, pdf_snippet(kind), 1)
}

/// [`sample_snippet`] ready to run on the CPU (inputs [`SAMPLE_INPUTS`], outputs [`SAMPLE_OUTPUTS`]).
pub fn sample_cpu(kind: LobeKind) -> Result<Compiled, CompileError> {
    crate::interpret::compile(&SAMPLE_INPUTS, sample_snippet(kind), 4)
}

/// A snippet as lines of `lang` (f32): locals declared; the outputs `return`ed (one) or declared by `names`.
fn print_snippet(stmts: &[Stmt], lang: Lang, names: Option<&[&str]>) -> String {
    let style = Style {
        lang,
        precision: Precision::F32,
    };
    let mut out = String::new();
    for (k, s) in stmts.iter().enumerate() {
        let line = match (*s, names) {
            (Stmt::Let(name, e), _) => style.let_(name, &style.expr(e)),
            (Stmt::Out(i, e), Some(names)) => style.let_(names[usize::from(i)], &style.expr(e)),
            (Stmt::Out(_, e), None) => format!("return {};", style.expr(e)),
        };
        if k > 0 {
            out.push_str("\n    ");
        }
        out.push_str(&line);
    }
    out
}

/// The template, C-like: `mut T name` is a variable, `T name` a constant local; `V` is the value type, `SWZ`
/// its swizzle of an amplitude `vec4`, `K` the component count.
const TEMPLATE: &str = "\
FN_LOBE_PDF {
    vec4 fa = sfr_mixture_data[5 * i];
    vec4 ft = sfr_mixture_data[5 * i + 1];
    vec4 fb = sfr_mixture_data[5 * i + 2];
    float x = dot(d, ft.xyz);
    float y = dot(d, fb.xyz);
    float z = dot(d, fa.xyz);
    float c = fa.w;
    float p = ft.w;
    float q = fb.w;
    float s2 = x * x + y * y;
    PDF
}
FN_PDF {
    vec3 d = normalize(dir);
    mut float acc = 0.0;
    FOR_I {
        acc += sfr_mixture_data[5 * i + 4].x * sfr_mixture_lobe_pdf(i, d);
    }
    return acc;
}
FN_VALUE {
    vec3 d = normalize(dir);
    mut V acc = V(0.0);
    FOR_I {
        acc += sfr_mixture_data[5 * i + 3]SWZ * sfr_mixture_lobe_pdf(i, d);
    }
    return acc;
}
FN_SAMPLE {
    float ux = clamp(u.x, 0.0, 0.99999994);
    mut int i = 0;
    mut float lo = 0.0;
    FOR_K {
        if (ux >= sfr_mixture_data[5 * k + 4].y) {
            i = k + 1;
            lo = sfr_mixture_data[5 * k + 4].y;
        }
    }
    float u0 = clamp((ux - lo) / sfr_mixture_data[5 * i + 4].x, 0.0, 0.99999994);
    float u1 = clamp(u.y, 0.0, 0.99999994);
    vec4 fa = sfr_mixture_data[5 * i];
    vec4 ft = sfr_mixture_data[5 * i + 1];
    vec4 fb = sfr_mixture_data[5 * i + 2];
    float p = ft.w;
    float q = fb.w;
    SAMPLE
    vec3 d = normalize(ft.xyz * (st * cp) + fb.xyz * (st * sp) + fa.xyz * z);
    return vec4(d, sfr_mixture_pdf(d));
}
";

/// The mixture's density `sfr_mixture_pdf(dir) -> float`, value `sfr_mixture_value(dir) -> V` (a scalar
/// for one channel, else a vector) and sampler `sfr_mixture_sample(u: vec2) -> vec4` (direction, pdf; the
/// component by `u.x` against the cumulative weights, `u.x` rescaled within it and `u.y` then sample the lobe).
/// `dir` need not be unit (nonzero). GLSL ES code expects the shader's default float precision to be highp.
pub fn mixture_shader(
    source: &MixtureSource<'_>,
    lang: Lang,
    precision: Precision,
) -> Result<String, ShaderError> {
    if precision != Precision::F32 {
        return Err(ShaderError::Mixture(
            "lobe mixtures are emitted at f32 only (their exponentials overflow f16)".into(),
        ));
    }
    let (kind, k, channels) = match source {
        MixtureSource::Baked(m) => (m.kind, m.len(), m.channels()),
        MixtureSource::Uniform {
            kind,
            components,
            channels,
            ..
        } => (*kind, *components, *channels),
    };
    if k == 0 {
        return Err(ShaderError::Mixture(
            "a mixture needs at least one component".into(),
        ));
    }
    if !(1..=4).contains(&channels) {
        return Err(ShaderError::Channels(channels));
    }
    let n = k * VEC4S_PER_COMPONENT;
    let wgsl = lang == Lang::Wgsl;
    let vec4 = |v: &[f32; 4]| -> String {
        let parts: Vec<String> = v.iter().map(|x| lit(*x, wgsl)).collect();
        match lang {
            Lang::Wgsl => format!("vec4<f32>({})", parts.join(", ")),
            Lang::Hlsl => format!("float4({})", parts.join(", ")),
            _ => format!("vec4({})", parts.join(", ")),
        }
    };
    let decl = match source {
        MixtureSource::Baked(m) => {
            let data = mixture_uniforms(m);
            if let Some(bad) = data.iter().flatten().find(|v| !v.is_finite()) {
                return Err(ShaderError::NotRepresentable {
                    value: f64::from(*bad),
                    precision,
                });
            }
            let items: Vec<String> = data.iter().map(vec4).collect();
            let items = items.join(",\n    ");
            match lang {
                Lang::Wgsl => format!(
                    "var<private> sfr_mixture_data: array<vec4<f32>, {n}> = array<vec4<f32>, {n}>(\n    {items}\n);\n"
                ),
                Lang::Glsl | Lang::GlslEs => {
                    format!("const vec4 sfr_mixture_data[{n}] = vec4[{n}](\n    {items}\n);\n")
                }
                Lang::Hlsl => {
                    format!("static const float4 sfr_mixture_data[{n}] = {{\n    {items}\n}};\n")
                }
            }
        }
        MixtureSource::Uniform { group, binding, .. } => match lang {
            Lang::Wgsl => format!(
                "@group({group}) @binding({binding}) var<uniform> sfr_mixture_data: array<vec4<f32>, {n}>;\n"
            ),
            Lang::Glsl => format!(
                "layout(std140, binding = {binding}) uniform SfrMixture {{\n    vec4 sfr_mixture_data[{n}];\n}};\n"
            ),
            Lang::GlslEs => {
                format!(
                    "layout(std140) uniform SfrMixture {{\n    vec4 sfr_mixture_data[{n}];\n}};\n"
                )
            }
            Lang::Hlsl => format!(
                "cbuffer SfrMixture : register(b{binding}) {{\n    float4 sfr_mixture_data[{n}];\n}};\n"
            ),
        },
    };
    let value_c = match channels {
        1 => "float".to_owned(),
        c => format!("vec{c}"),
    };
    let swz = match channels {
        1 => ".x",
        2 => ".xy",
        3 => ".xyz",
        _ => "",
    };
    let body = TEMPLATE
        .replace("SWZ", swz)
        .replace(" V ", &format!(" {value_c} "))
        .replace(
            "V(0.0)",
            &if lang == Lang::Hlsl {
                // HLSL splats a scalar by a cast (DXC rejects `float3(0.0)`)
                format!("({value_c})0.0")
            } else {
                format!("{value_c}(0.0)")
            },
        );
    let (fn_lobe, fn_pdf, fn_value, fn_sample, for_i, for_k) = match lang {
        Lang::Wgsl => (
            "fn sfr_mixture_lobe_pdf(i: i32, d: vec3<f32>) -> f32".to_owned(),
            "fn sfr_mixture_pdf(dir: vec3<f32>) -> f32".to_owned(),
            format!(
                "fn sfr_mixture_value(dir: vec3<f32>) -> {}",
                wgsl_type(&value_c)
            ),
            "fn sfr_mixture_sample(u: vec2<f32>) -> vec4<f32>".to_owned(),
            format!("for (var i = 0; i < {k}; i++)"),
            format!("for (var k = 0; k < {}; k++)", k - 1),
        ),
        _ => (
            "float sfr_mixture_lobe_pdf(int i, vec3 d)".to_owned(),
            "float sfr_mixture_pdf(vec3 dir)".to_owned(),
            format!("{value_c} sfr_mixture_value(vec3 dir)"),
            "vec4 sfr_mixture_sample(vec2 u)".to_owned(),
            format!("for (int i = 0; i < {k}; i++)"),
            format!("for (int k = 0; k < {}; k++)", k - 1),
        ),
    };
    let body = body
        .replace("FN_LOBE_PDF", &fn_lobe)
        .replace("FN_PDF", &fn_pdf)
        .replace("FN_VALUE", &fn_value)
        .replace("FN_SAMPLE", &fn_sample)
        .replace("FOR_I", &for_i)
        .replace("FOR_K", &for_k);
    let body = match lang {
        Lang::Wgsl => to_wgsl(&body),
        Lang::Hlsl => to_hlsl(&body),
        Lang::Glsl | Lang::GlslEs => body.replace("mut ", ""),
    };
    let body = body
        .replace(
            "    PDF\n",
            &format!("    {}\n", print_snippet(pdf_snippet(kind), lang, None)),
        )
        .replace(
            "    SAMPLE\n",
            &format!(
                "    {}\n",
                print_snippet(sample_snippet(kind), lang, Some(&SAMPLE_OUTPUTS))
            ),
        );
    Ok(format!(
        "// sfr-shader: a mixture of {k} {kind} lobes ({channels} channel{}), {lang} f32: density, value, sampling.\n// Printed from the templates of sfr-shader's mixture module (docs/SHADERS.md); regenerate, do not edit.\n{decl}{body}",
        if channels == 1 { "" } else { "s" },
        kind = kind.name()
    ))
}

/// An `f32` constant with a decimal point (`f` suffix in WGSL).
fn lit(v: f32, wgsl: bool) -> String {
    let mut s = format!("{v:?}");
    if !s.contains('.') && !s.contains('e') && !s.contains("inf") && !s.contains("NaN") {
        s.push_str(".0");
    }
    if wgsl { s + "f" } else { s }
}

fn wgsl_type(c_type: &str) -> String {
    match c_type {
        "float" => "f32".into(),
        v => format!("{v}<f32>"),
    }
}

/// C-like template to WGSL: declarations become `let`/`var`, vector constructors get their element type.
fn to_wgsl(body: &str) -> String {
    let mut out = String::new();
    for line in body.lines() {
        let indent = &line[..line.len() - line.trim_start().len()];
        let rest = line.trim_start();
        let mut converted = rest.to_owned();
        for ty in ["float", "int", "vec2", "vec3", "vec4"] {
            if let Some(decl) = rest.strip_prefix(&format!("mut {ty} ")) {
                converted = format!("var {decl}");
                break;
            }
            if let Some(decl) = rest.strip_prefix(&format!("{ty} "))
                && rest.contains(" = ")
            {
                converted = format!("let {decl}");
                break;
            }
        }
        for v in ["vec2", "vec3", "vec4"] {
            converted = converted.replace(&format!("{v}("), &format!("{v}<f32>("));
        }
        converted = converted.replace("float(", "f32(");
        out.push_str(indent);
        out.push_str(&converted);
        out.push('\n');
    }
    out
}

/// C-like template to HLSL: vector types renamed, no `mut`.
fn to_hlsl(body: &str) -> String {
    body.replace("mut ", "")
        .replace("vec2", "float2")
        .replace("vec3", "float3")
        .replace("vec4", "float4")
}
