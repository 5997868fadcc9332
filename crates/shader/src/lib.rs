//! Shader code for sfr's bases and lobe mixtures: WGSL, GLSL and HLSL printed from the generator's
//! language-neutral straight-line programs (`generated/`, written by `cargo codegen` from the same exact
//! recurrences and in the same order of operations as sfr-core's Rust evaluators). `docs/SHADERS.md`
//! describes what is emitted, the conventions and how it is validated.
//!
//! ```
//! use sfr_core::Family;
//! use sfr_shader::{BasisShader, Coefficients, Lang, Precision};
//! let shader = BasisShader::new(Family::Sh, 2, Lang::Wgsl, Precision::F32)?;
//! let wgsl = shader.eval();
//! assert!(wgsl.contains("fn sfr_sh2_eval(d: vec3<f32>) -> array<f32, 9>"));
//! // one channel, coefficients baked in as constants
//! let coefficients = vec![vec![1.0; 9]];
//! let code = shader.reconstruct(&Coefficients::Baked(&coefficients))?;
//! assert!(code.contains("fn sfr_sh2_reconstruct(d: vec3<f32>) -> f32"));
//! # Ok::<(), sfr_shader::ShaderError>(())
//! ```

#[rustfmt::skip]
mod generated;
mod interpret;
pub mod mixture;
mod print;
pub mod program;

use core::fmt;
use core::str::FromStr;
pub use interpret::{CompileError, Compiled, round_f16};
pub use mixture::{MixtureSource, mixture_shader, mixture_uniforms};
use print::Style;
use program::{Program, Stmt};
use sfr_core::{Domain, Family};

/// A shading language.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Lang {
    /// WGSL (WebGPU).
    Wgsl,
    /// GLSL 4.50 (OpenGL 4.5, Vulkan through glslang).
    Glsl,
    /// GLSL ES 3.00 (WebGL 2, OpenGL ES 3.0).
    GlslEs,
    /// HLSL (shader model 5 and later).
    Hlsl,
}

impl Lang {
    /// Every language.
    pub const ALL: [Lang; 4] = [Lang::Wgsl, Lang::Glsl, Lang::GlslEs, Lang::Hlsl];

    /// `wgsl`, `glsl`, `glsl-es` or `hlsl`.
    pub fn name(self) -> &'static str {
        match self {
            Lang::Wgsl => "wgsl",
            Lang::Glsl => "glsl",
            Lang::GlslEs => "glsl-es",
            Lang::Hlsl => "hlsl",
        }
    }
}

impl fmt::Display for Lang {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Lang {
    type Err = ShaderError;
    fn from_str(s: &str) -> Result<Lang, ShaderError> {
        Lang::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| ShaderError::UnknownLang(sfr_core::text::shorten(s)))
    }
}

/// The arithmetic precision of the emitted code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Precision {
    /// 32-bit floats.
    F32,
    /// 16-bit floats: WGSL `f16` (`enable f16;`), GLSL `float16_t`
    /// (`GL_EXT_shader_explicit_arithmetic_types_float16`), GLSL ES `mediump`, HLSL `min16float`.
    F16,
}

impl Precision {
    /// Both precisions.
    pub const ALL: [Precision; 2] = [Precision::F32, Precision::F16];

    /// `f32` or `f16`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F16 => "f16",
        }
    }
}

impl fmt::Display for Precision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Precision {
    type Err = ShaderError;
    fn from_str(s: &str) -> Result<Precision, ShaderError> {
        Precision::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| ShaderError::UnknownPrecision(sfr_core::text::shorten(s)))
    }
}

/// Why no shader code could be made. `Display` is one line.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ShaderError {
    /// Not a language name (the text, shortened).
    UnknownLang(String),
    /// Not a precision name (the text, shortened).
    UnknownPrecision(String),
    /// The family has no generated program at this degree.
    Degree {
        /// The family.
        family: Family,
        /// The degree asked for.
        degree: u32,
    },
    /// Reconstruction needs 1 to 4 channels.
    Channels(usize),
    /// A channel's coefficient count differs from the basis size.
    CoefficientCount {
        /// The channel.
        channel: usize,
        /// The basis size.
        expected: usize,
        /// The count given.
        got: usize,
    },
    /// A constant to bake in is not finite, or not finite once rounded to the precision.
    NotRepresentable {
        /// The value.
        value: f64,
        /// The precision.
        precision: Precision,
    },
    /// The mixture cannot be emitted (see the message).
    Mixture(String),
}

impl fmt::Display for ShaderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ShaderError::UnknownLang(s) => write!(
                f,
                "unknown shader language '{s}' (expected wgsl, glsl, glsl-es or hlsl)"
            ),
            ShaderError::UnknownPrecision(s) => {
                write!(f, "unknown precision '{s}' (expected f32 or f16)")
            }
            ShaderError::Degree { family, degree } => match family.fixed_degree() {
                Some(fixed) => write!(
                    f,
                    "{family} has degree {fixed} only (shader code was asked for degree {degree})"
                ),
                None => write!(
                    f,
                    "{family} has shader code for degrees 0..={} only (asked for {degree})",
                    sfr_core::GENERATED_MAX_DEGREE
                ),
            },
            ShaderError::Channels(n) => {
                write!(f, "reconstruction needs 1 to 4 channels (got {n})")
            }
            ShaderError::CoefficientCount {
                channel,
                expected,
                got,
            } => write!(
                f,
                "channel {channel} has {got} coefficients; the basis has {expected}"
            ),
            ShaderError::NotRepresentable { value, precision } => {
                write!(f, "constant {value} is not a finite {precision} value")
            }
            ShaderError::Mixture(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for ShaderError {}

/// The generated straight-line program of `family` at `degree` (0..=10; `h4` 1, `h6` 2 only).
///
/// ```
/// let p = sfr_shader::program_of(sfr_core::Family::Zernike, 3)?;
/// assert_eq!(p.len, 10);
/// # Ok::<(), sfr_shader::ShaderError>(())
/// ```
pub fn program_of(family: Family, degree: u32) -> Result<&'static Program, ShaderError> {
    generated::programs(family.name())
        .and_then(|ps| ps.iter().find(|p| p.degree == degree))
        .ok_or(ShaderError::Degree { family, degree })
}

/// The gradient program of `family` at `degree`: `4 n` outputs, value `k` at `4k` and its surface gradient (the
/// gradient of `f(d / |d|)` at the unit direction, tangent to the sphere) at `4k + 1 .. 4k + 3`, from the
/// program of [`program_of`] by forward-mode differentiation in the generator (`docs/SHADERS.md`, "Gradients").
///
/// ```
/// // Y_1^0 = sqrt(3 / 4π) z: its surface gradient at the equator (1, 0, 0) is sqrt(3 / 4π) (0, 0, 1)
/// let g = sfr_shader::gradient_of(sfr_core::Family::Sh, 1)?.compile().unwrap();
/// let mut out = [0.0f32; 16];
/// g.run_f32([1.0, 0.0, 0.0], &mut out);
/// assert!((out[8 + 3] - 0.48860252).abs() < 1e-7 && out[8 + 1].abs() < 1e-7);
/// # Ok::<(), sfr_shader::ShaderError>(())
/// ```
pub fn gradient_of(family: Family, degree: u32) -> Result<&'static Program, ShaderError> {
    generated::gradients(family.name())
        .and_then(|ps| ps.iter().find(|p| p.degree == degree))
        .ok_or(ShaderError::Degree { family, degree })
}

/// The direction rule of every emitted evaluator, from the inputs `dx, dy, dz` to the unit `x, y, z` the
/// program reads. On the sphere: `d / |d|` (the zero vector gives NaN). On the upper hemisphere: `z` is first
/// clamped to `max(z, 0)`, so a direction below the horizon is evaluated at the horizon direction of the same
/// azimuth (continuous, never NaN); straight down, and the zero vector, give `(1, 0, 0)`.
pub fn preamble(domain: Domain) -> &'static [Stmt] {
    const SPHERE: &[Stmt] = &[
        Stmt::Let("n2", "dx * dx + dy * dy + dz * dz"),
        Stmt::Let("ninv", "1.0 / sqrt(n2)"),
        Stmt::Let("x", "dx * ninv"),
        Stmt::Let("y", "dy * ninv"),
        Stmt::Let("z", "dz * ninv"),
    ];
    const HEMISPHERE: &[Stmt] = &[
        Stmt::Let("hz", "max(dz, 0.0)"),
        Stmt::Let("n2", "dx * dx + dy * dy + hz * hz"),
        Stmt::Let("ninv", "1.0 / sqrt(ifpos(n2, n2, 1.0))"),
        Stmt::Let("x", "ifpos(n2, dx * ninv, 1.0)"),
        Stmt::Let("y", "dy * ninv"),
        Stmt::Let("z", "hz * ninv"),
    ];
    match domain {
        Domain::Sphere => SPHERE,
        Domain::UpperHemisphere => HEMISPHERE,
    }
}

/// Where a reconstruction reads its coefficients from.
#[derive(Clone, Copy, Debug)]
#[non_exhaustive]
pub enum Coefficients<'a> {
    /// A uniform buffer of `vec4`s: coefficient `i` of channel `c` is float `j = i * channels + c`, component
    /// `j % 4` of element `j / 4` (std140-compatible). WGSL `@group(group) @binding(binding)`, GLSL
    /// `binding = binding`, HLSL `register(b{binding})`; GLSL ES has no binding qualifier.
    Uniform {
        /// 1 to 4.
        channels: usize,
        /// WGSL bind group.
        group: u32,
        /// Binding (register) number.
        binding: u32,
    },
    /// Constants baked in: `coefficients[channel][i]` (as `sfr_core::FittedBasis::coefficients`), 1 to 4
    /// channels.
    Baked(&'a [Vec<f64>]),
}

/// Shader code of one family at one degree, language and precision.
#[derive(Clone, Copy, Debug)]
pub struct BasisShader {
    family: Family,
    program: &'static Program,
    style: Style,
}

impl BasisShader {
    /// The shader of `family` at `degree` (0..=10; `h4` 1, `h6` 2 only).
    pub fn new(
        family: Family,
        degree: u32,
        lang: Lang,
        precision: Precision,
    ) -> Result<BasisShader, ShaderError> {
        Ok(BasisShader {
            family,
            program: program_of(family, degree)?,
            style: Style { lang, precision },
        })
    }

    /// The number of basis values.
    pub fn len(&self) -> usize {
        self.program.len
    }

    /// Whether there are no basis values (never).
    pub fn is_empty(&self) -> bool {
        self.program.len == 0
    }

    /// The generated program behind it.
    pub fn program(&self) -> &'static Program {
        self.program
    }

    /// `sfr_{family}{degree}`: the stem of the emitted names.
    pub fn stem(&self) -> String {
        format!(
            "sfr_{}{}",
            self.family.name().replace('-', "_"),
            self.program.degree
        )
    }

    /// The name of the evaluation function.
    pub fn eval_name(&self) -> String {
        format!("{}_eval", self.stem())
    }

    /// The name of the reconstruction function.
    pub fn reconstruct_name(&self) -> String {
        format!("{}_reconstruct", self.stem())
    }

    /// Exactly what the emitted evaluation function computes, on the CPU: preamble and program, inputs
    /// `dx, dy, dz`. Run it with [`Compiled::run_rounded`] at the shader's precision.
    pub fn cpu(&self) -> Result<Compiled, CompileError> {
        let mut stmts = preamble(self.family.domain()).to_vec();
        stmts.extend_from_slice(self.program.stmts);
        interpret::compile(&["dx", "dy", "dz"], &stmts, self.program.len)
    }

    /// The direction preamble alone on the CPU: inputs `dx, dy, dz`, outputs the `x, y, z` the program reads.
    pub fn cpu_direction(&self) -> Result<Compiled, CompileError> {
        let mut stmts = preamble(self.family.domain()).to_vec();
        stmts.extend_from_slice(&[Stmt::Out(0, "x"), Stmt::Out(1, "y"), Stmt::Out(2, "z")]);
        interpret::compile(&["dx", "dy", "dz"], &stmts, 3)
    }

    fn header(&self, what: &str) -> String {
        let s = self.style;
        let mut h = format!(
            "// sfr-shader: {what} of {} degree {} ({} values), {} {}.\n// Printed from the straight-line program of `cargo codegen` (docs/SHADERS.md); regenerate, do not edit.\n",
            self.family, self.program.degree, self.program.len, s.lang, s.precision
        );
        h.push_str(&directives(s.lang, s.precision));
        h
    }

    /// The evaluation function, with the language's directives for the precision first: WGSL
    /// `fn sfr_F_eval(d: vec3<T>) -> array<T, N>`; GLSL and HLSL `void sfr_F_eval(vec3 d, out float b[N])`.
    pub fn eval(&self) -> String {
        let mut out = self.header("evaluation");
        out.push_str(&self.eval_function());
        out
    }

    fn eval_function(&self) -> String {
        self.function(&self.eval_name(), self.program)
    }

    /// `name(d)` computing the outputs of `program` after the direction preamble.
    fn function(&self, name: &str, program: &Program) -> String {
        let s = self.style;
        let n = program.len;
        let ty = s.scalar();
        let v3 = s.vector(3);
        let mut out = match s.lang {
            Lang::Wgsl => {
                format!("fn {name}(d: {v3}) -> array<{ty}, {n}> {{\n    var b: array<{ty}, {n}>;\n")
            }
            Lang::Glsl | Lang::GlslEs => {
                format!("void {name}({v3} d, out {ty} b[{n}]) {{\n")
            }
            Lang::Hlsl => format!("void {name}({v3} d, out {ty} b[{n}]) {{\n"),
        };
        for (c, v) in [("x", "dx"), ("y", "dy"), ("z", "dz")] {
            out.push_str(&format!("    {}\n", s.let_(v, &format!("d.{c}"))));
        }
        out.push_str(&s.stmts(preamble(self.family.domain()), "b", "    "));
        out.push_str(&s.stmts(program.stmts, "b", "    "));
        if s.lang == Lang::Wgsl {
            out.push_str("    return b;\n");
        }
        out.push_str("}\n");
        out
    }

    /// The name of the gradient function.
    pub fn gradient_name(&self) -> String {
        format!("{}_gradient", self.stem())
    }

    /// The gradient function, with the language's directives first: WGSL
    /// `fn sfr_F_gradient(d: vec3<T>) -> array<T, 4N>`; GLSL and HLSL `void sfr_F_gradient(vec3 d, out float
    /// b[4N])`. Entries `4k .. 4k + 3` are basis value `k` and its surface gradient at `d / |d|` (tangent to the
    /// sphere; on the upper hemisphere at the clamped direction, as the evaluation). [`gradient_of`] has the
    /// program; near the poles and the horizon some families' gradients are unbounded (`docs/SHADERS.md`).
    pub fn gradient(&self) -> String {
        let mut out = self.header("values and surface gradients");
        out.push_str(&self.gradient_function());
        out
    }

    /// The gradient function alone, without directives: to append to the code of [`BasisShader::eval`] or
    /// [`BasisShader::reconstruct`] of the same shader.
    pub fn gradient_function(&self) -> String {
        let program = gradient_of(self.family, self.program.degree)
            .expect("every program has a gradient program");
        self.function(&self.gradient_name(), program)
    }

    /// What the emitted gradient function computes, on the CPU: preamble and gradient program, inputs
    /// `dx, dy, dz`, `4 n` outputs.
    pub fn cpu_gradient(&self) -> Result<Compiled, CompileError> {
        let program = gradient_of(self.family, self.program.degree)
            .expect("every program has a gradient program");
        let mut stmts = preamble(self.family.domain()).to_vec();
        stmts.extend_from_slice(program.stmts);
        interpret::compile(&["dx", "dy", "dz"], &stmts, program.len)
    }

    /// The evaluation function and a reconstruction function `sfr_F_reconstruct(d) -> value` (a scalar for
    /// one channel, else a vector of `channels` components) summing the basis values times the coefficients.
    pub fn reconstruct(&self, coefficients: &Coefficients<'_>) -> Result<String, ShaderError> {
        let s = self.style;
        let n = self.program.len;
        let channels = match coefficients {
            Coefficients::Uniform { channels, .. } => *channels,
            Coefficients::Baked(c) => c.len(),
        };
        if !(1..=4).contains(&channels) {
            return Err(ShaderError::Channels(channels));
        }
        let stem = self.stem();
        let buffer = format!("{stem}_coeffs");
        let mut decl = String::new();
        // the coefficient of basis function i as an expression of the value type
        let terms: Vec<String> = match coefficients {
            Coefficients::Uniform { group, binding, .. } => {
                let k = (n * channels).div_ceil(4);
                let block = format!("Sfr{}Coeffs", camel(&stem));
                decl = match s.lang {
                    Lang::Wgsl => format!(
                        "@group({group}) @binding({binding}) var<uniform> {buffer}: array<vec4<f32>, {k}>;\n"
                    ),
                    Lang::Glsl => format!(
                        "layout(std140, binding = {binding}) uniform {block} {{\n    vec4 {buffer}[{k}];\n}};\n"
                    ),
                    Lang::GlslEs => format!(
                        "layout(std140) uniform {block} {{\n    highp vec4 {buffer}[{k}];\n}};\n"
                    ),
                    Lang::Hlsl => format!(
                        "cbuffer {block} : register(b{binding}) {{\n    float4 {buffer}[{k}];\n}};\n"
                    ),
                };
                (0..n)
                    .map(|i| {
                        let parts: Vec<String> = (0..channels)
                            .map(|c| {
                                let j = i * channels + c;
                                format!("{buffer}[{}].{}", j / 4, ['x', 'y', 'z', 'w'][j % 4])
                            })
                            .collect();
                        if channels == 1 {
                            s.convert_f32(&parts[0])
                        } else {
                            let f32_vec = match s.lang {
                                Lang::Wgsl => format!("vec{channels}<f32>"),
                                Lang::Glsl => format!("vec{channels}"),
                                Lang::GlslEs => format!("highp vec{channels}"),
                                Lang::Hlsl => format!("float{channels}"),
                            };
                            let f32_vec = f32_vec.trim_start_matches("highp ").to_owned();
                            s.convert_f32_vector(
                                channels,
                                &format!("{f32_vec}({})", parts.join(", ")),
                            )
                        }
                    })
                    .collect()
            }
            Coefficients::Baked(c) => {
                for (channel, row) in c.iter().enumerate() {
                    if row.len() != n {
                        return Err(ShaderError::CoefficientCount {
                            channel,
                            expected: n,
                            got: row.len(),
                        });
                    }
                }
                let mut terms = Vec::with_capacity(n);
                for i in 0..n {
                    let mut parts = Vec::with_capacity(channels);
                    for row in c.iter() {
                        parts.push(constant(s, row[i])?);
                    }
                    terms.push(if channels == 1 {
                        parts.remove(0)
                    } else {
                        format!(
                            "{}({})",
                            s.vector(channels)
                                .trim_start_matches("highp ")
                                .trim_start_matches("mediump "),
                            parts.join(", ")
                        )
                    });
                }
                terms
            }
        };
        let value = s.value_type(channels);
        let v3 = s.vector(3);
        let eval = self.eval_name();
        let name = self.reconstruct_name();
        let zero = s.literal(0.0);
        let plain_value = value
            .trim_start_matches("highp ")
            .trim_start_matches("mediump ");
        let mut body = match s.lang {
            Lang::Wgsl => format!(
                "fn {name}(d: {v3}) -> {value} {{\n    let b = {eval}(d);\n    var v = {plain_value}({zero});\n"
            ),
            Lang::Glsl | Lang::GlslEs | Lang::Hlsl => {
                let ty = s.scalar();
                // HLSL splats a scalar by a cast (DXC rejects `float3(0.0)`)
                let init = if s.lang == Lang::Hlsl {
                    format!("({plain_value}){zero}")
                } else {
                    format!("{plain_value}({zero})")
                };
                format!(
                    "{value} {name}({v3} d) {{\n    {ty} b[{n}];\n    {eval}(d, b);\n    {value} v = {init};\n"
                )
            }
        };
        for (i, t) in terms.iter().enumerate() {
            body.push_str(&format!("    v += b[{i}] * {t};\n"));
        }
        body.push_str("    return v;\n}\n");
        let mut out = self.header(match coefficients {
            Coefficients::Uniform { .. } => "reconstruction from a uniform buffer",
            Coefficients::Baked(_) => "reconstruction with baked coefficients",
        });
        out.push_str(&decl);
        out.push_str(&self.eval_function());
        out.push_str(&body);
        Ok(out)
    }
}

/// A constant to bake in, checked to stay finite at the precision.
pub(crate) fn constant(s: Style, v: f64) -> Result<String, ShaderError> {
    let rounded = match s.precision {
        Precision::F32 => f64::from(v as f32),
        Precision::F16 => round_f16(v),
    };
    if !rounded.is_finite() {
        return Err(ShaderError::NotRepresentable {
            value: v,
            precision: s.precision,
        });
    }
    Ok(s.literal(v))
}

/// `sfr_sh2` as `SfrSh2`.
fn camel(stem: &str) -> String {
    stem.split('_')
        .skip(1)
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect()
}

/// The lines a module needs before code of this precision: WGSL `enable f16;`, GLSL the float16 extension.
pub fn directives(lang: Lang, precision: Precision) -> String {
    match (lang, precision) {
        (Lang::Wgsl, Precision::F16) => "enable f16;\n".into(),
        (Lang::Glsl, Precision::F16) => {
            "#extension GL_EXT_shader_explicit_arithmetic_types_float16 : require\n".into()
        }
        _ => String::new(),
    }
}
