//! Helpers shared by the shader tests: every program, deterministic directions, and test entry points that
//! call the emitted functions (so that validators see them used).

#![allow(dead_code, reason = "each test file uses a part")]

use sfr_core::Family;
use sfr_shader::{BasisShader, Coefficients, Lang, Precision};

/// Every (family, degree) with a generated program: 9 families, 0..=10 (`h4` 1, `h6` 2): 7 x 11 + 2 = 79 programs.
pub fn all_programs() -> Vec<(Family, u32)> {
    let mut out = Vec::new();
    for family in Family::ALL {
        for degree in 0..=10 {
            if sfr_shader::program_of(family, degree).is_ok() {
                out.push((family, degree));
            }
        }
    }
    out
}

/// `n` directions from a fixed sequence (a Fibonacci sphere), plus the poles, the axes and near-horizon ones.
pub fn directions(n: usize) -> Vec<[f64; 3]> {
    let mut out = vec![
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.6, 0.8, 0.0],
        [0.6, -0.8, 1e-7],
        [1e-4, 2e-4, 1.0],
    ];
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let phi = golden * i as f64;
        out.push([r * phi.cos(), r * phi.sin(), z]);
    }
    out.into_iter()
        .map(|d| {
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            d.map(|c| c / n)
        })
        .collect()
}

/// Some made-up coefficients: 3 channels.
pub fn coefficients(n: usize) -> Vec<Vec<f64>> {
    (0..3)
        .map(|c| {
            (0..n)
                .map(|i| ((i * 7 + c * 3) % 11) as f64 / 10.0 - 0.45)
                .collect()
        })
        .collect()
}

/// The three kinds of program each validator sees.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// The evaluation function.
    Eval,
    /// Reconstruction of three channels from a uniform buffer.
    Uniform,
    /// Reconstruction of one channel, coefficients baked in.
    Baked,
    /// The gradient function (values and surface gradients).
    Gradient,
}

pub const KINDS: [Kind; 4] = [Kind::Eval, Kind::Uniform, Kind::Baked, Kind::Gradient];

/// A complete shader module: the emitted code and a compute (fragment for GLSL ES) entry point `main`
/// that calls it and stores the result.
pub fn module(shader: &BasisShader, lang: Lang, precision: Precision, kind: Kind) -> String {
    let n = shader.len();
    let code = match kind {
        Kind::Eval => shader.eval(),
        Kind::Uniform => shader
            .reconstruct(&Coefficients::Uniform {
                channels: 3,
                group: 0,
                binding: 1,
            })
            .expect("uniform reconstruction"),
        Kind::Baked => {
            let c = coefficients(n);
            shader
                .reconstruct(&Coefficients::Baked(&c[..1]))
                .expect("baked reconstruction")
        }
        Kind::Gradient => shader.gradient(),
    };
    let grad = shader.gradient_name();
    let f16 = precision == Precision::F16;
    let eval = shader.eval_name();
    let rec = shader.reconstruct_name();
    match lang {
        Lang::Wgsl => {
            let (t, lit) = if f16 { ("f16", "h") } else { ("f32", "f") };
            let dir = format!("vec3<{t}>(0.3{lit}, -0.4{lit}, 0.5{lit})");
            let body = match kind {
                Kind::Eval => {
                    format!(
                        "let b = {eval}({dir});\n    sfr_out[0] = f32(b[0]) + f32(b[{}]);",
                        n - 1
                    )
                }
                Kind::Uniform => {
                    format!("let v = {rec}({dir});\n    sfr_out[0] = f32(v.x + v.y + v.z);")
                }
                Kind::Baked => format!("sfr_out[0] = f32({rec}({dir}));"),
                Kind::Gradient => format!(
                    "let g = {grad}({dir});\n    sfr_out[0] = f32(g[1]) + f32(g[{}]);",
                    4 * n - 1
                ),
            };
            format!(
                "{code}\n@group(3) @binding(0) var<storage, read_write> sfr_out: array<f32>;\n@compute @workgroup_size(1)\nfn main() {{\n    {body}\n}}\n"
            )
        }
        Lang::Glsl | Lang::GlslEs => {
            let es = lang == Lang::GlslEs;
            let (t, v3) = match (es, f16) {
                (false, false) => ("float", "vec3"),
                (false, true) => ("float16_t", "f16vec3"),
                (true, false) => ("highp float", "highp vec3"),
                (true, true) => ("mediump float", "mediump vec3"),
            };
            let ctor = v3
                .trim_start_matches("highp ")
                .trim_start_matches("mediump ");
            let dir = format!("{ctor}(0.3, -0.4, 0.5)");
            let value = match kind {
                Kind::Eval => format!(
                    "{t} b[{n}];\n    {eval}({dir}, b);\n    float r = float(b[0]) + float(b[{}]);",
                    n - 1
                ),
                Kind::Uniform => {
                    format!("{v3} v = {rec}({dir});\n    float r = float(v.x + v.y + v.z);")
                }
                Kind::Baked => format!("float r = float({rec}({dir}));"),
                Kind::Gradient => format!(
                    "{t} g[{}];\n    {grad}({dir}, g);\n    float r = float(g[1]) + float(g[{}]);",
                    4 * n,
                    4 * n - 1
                ),
            };
            if es {
                format!(
                    "#version 300 es\nprecision highp float;\n{code}\nout vec4 sfr_colour;\nvoid main() {{\n    {value}\n    sfr_colour = vec4(r);\n}}\n"
                )
            } else {
                format!(
                    "#version 450\n{code}\nlayout(local_size_x = 1) in;\nlayout(std430, binding = 7) buffer SfrOut {{\n    float sfr_out[];\n}};\nvoid main() {{\n    {value}\n    sfr_out[0] = r;\n}}\n"
                )
            }
        }
        Lang::Hlsl => {
            let (t, v3) = if f16 {
                ("min16float", "min16float3")
            } else {
                ("float", "float3")
            };
            let dir = format!("{v3}(0.3, -0.4, 0.5)");
            let value = match kind {
                Kind::Eval => format!(
                    "{t} b[{n}];\n    {eval}({dir}, b);\n    float r = (float)b[0] + (float)b[{}];",
                    n - 1
                ),
                Kind::Uniform => {
                    format!("{v3} v = {rec}({dir});\n    float r = (float)(v.x + v.y + v.z);")
                }
                Kind::Baked => format!("float r = (float){rec}({dir});"),
                Kind::Gradient => format!(
                    "{t} g[{}];\n    {grad}({dir}, g);\n    float r = (float)g[1] + (float)g[{}];",
                    4 * n,
                    4 * n - 1
                ),
            };
            format!(
                "{code}\nRWStructuredBuffer<float> sfr_out : register(u7);\n[numthreads(1, 1, 1)]\nvoid main() {{\n    {value}\n    sfr_out[0] = r;\n}}\n"
            )
        }
    }
}

/// Mixtures of every lobe kind to emit: three components (one of weight 0), scalar or with three channels.
pub fn mixtures() -> Vec<sfr_core::mixture::Mixture> {
    use sfr_core::lobes::{Frame, Lobe, LobeKind};
    use sfr_core::mixture::Mixture;
    let mut out = Vec::new();
    for kind in LobeKind::ALL {
        let s = match kind {
            LobeKind::Beckmann => [[0.2, 0.2], [0.05, 0.05], [1.0, 1.0]],
            LobeKind::BeckmannAniso | LobeKind::CosineAniso => {
                [[10.0, 100.0], [400.0, 50.0], [2.0, 2.0]]
            }
            _ => [[20.0; 2], [300.0; 2], [2.0; 2]],
        };
        let frames = [
            Frame::new([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]).unwrap(),
            Frame::new([0.6, 0.0, 0.8], [0.0, 1.0, 0.0]).unwrap(),
            Frame::from_axis([-0.3, 0.9, 0.3]),
        ];
        let lobes: Vec<Lobe> = frames
            .iter()
            .zip(s)
            .map(|(f, s)| Lobe::new(kind, *f, s).unwrap())
            .collect();
        let m = Mixture::new(kind, vec![0.7, 0.0, 0.3], lobes, 2.5).unwrap();
        out.push(m.clone());
        out.push(
            m.with_colour(3, vec![1.0, 0.5, 0.25, 0.0, 0.0, 0.0, 0.2, 0.3, 0.4])
                .unwrap(),
        );
    }
    out
}

/// A module calling the mixture's three functions from an entry point, as [`module`] does for bases.
pub fn mixture_module(code: &str, lang: Lang, channels: usize) -> String {
    let first = if channels == 1 { "" } else { ".x" };
    match lang {
        Lang::Wgsl => format!(
            "{code}\n@group(3) @binding(0) var<storage, read_write> sfr_out: array<f32>;\n@compute @workgroup_size(1)\nfn main() {{\n    let s = sfr_mixture_sample(vec2<f32>(0.3, 0.7));\n    sfr_out[0] = s.w + sfr_mixture_pdf(s.xyz) + sfr_mixture_value(s.xyz){first};\n}}\n"
        ),
        Lang::Glsl => format!(
            "#version 450\n{code}\nlayout(local_size_x = 1) in;\nlayout(std430, binding = 7) buffer SfrOut {{\n    float sfr_out[];\n}};\nvoid main() {{\n    vec4 s = sfr_mixture_sample(vec2(0.3, 0.7));\n    sfr_out[0] = s.w + sfr_mixture_pdf(s.xyz) + sfr_mixture_value(s.xyz){first};\n}}\n"
        ),
        Lang::GlslEs => format!(
            "#version 300 es\nprecision highp float;\n{code}\nout vec4 sfr_colour;\nvoid main() {{\n    vec4 s = sfr_mixture_sample(vec2(0.3, 0.7));\n    sfr_colour = vec4(s.w + sfr_mixture_pdf(s.xyz) + sfr_mixture_value(s.xyz){first});\n}}\n"
        ),
        Lang::Hlsl => format!(
            "{code}\nRWStructuredBuffer<float> sfr_out : register(u7);\n[numthreads(1, 1, 1)]\nvoid main() {{\n    float4 s = sfr_mixture_sample(float2(0.3, 0.7));\n    sfr_out[0] = s.w + sfr_mixture_pdf(s.xyz) + sfr_mixture_value(s.xyz){first};\n}}\n"
        ),
    }
}

/// Every mixture module of a language: each kind baked (scalar and colour) and from a uniform buffer.
pub fn mixture_modules(lang: Lang) -> Vec<(String, String)> {
    use sfr_shader::mixture::{MixtureSource, mixture_shader};
    let mut out = Vec::new();
    for m in mixtures() {
        let code = mixture_shader(&MixtureSource::Baked(&m), lang, Precision::F32).unwrap();
        out.push((
            format!("{}_baked_{}", m.kind.name(), m.channels()),
            mixture_module(&code, lang, m.channels()),
        ));
        if m.channels() == 3 {
            let source = MixtureSource::Uniform {
                kind: m.kind,
                components: 3,
                channels: 3,
                group: 0,
                binding: 2,
            };
            let code = mixture_shader(&source, lang, Precision::F32).unwrap();
            out.push((
                format!("{}_uniform_3", m.kind.name()),
                mixture_module(&code, lang, 3),
            ));
        }
    }
    out
}
