//! `sfr`: the command-line tool of sfr (spherical function representations).
//!
//! Results are JSON on stdout; errors are one line on stderr with a non-zero exit code.

use clap::{Parser, Subcommand, ValueEnum};
use serde::Serialize;
use sfr_core::expansion::FittedBasis;
use sfr_core::{Basis, Family};
use sfr_io::model::{BasisModel, Model};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod fitting;
mod io;
mod mixture;
mod probes;
mod progress;
mod shader;
mod survey;
mod transform;

/// Evaluate, fit and compare spherical function representations.
#[derive(Parser, Debug)]
#[command(name = "sfr", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Compare every representation on a scene: error against size and against evaluation time, charts, contact
    /// sheet. With no --input, runs on the embedded default scene (a CC0 apartment interior) on the sphere and the upper
    /// hemisphere.
    Survey {
        /// Input images (.exr, .hdr) or samples CSVs; repeat for several (one result folder each and a summary).
        #[arg(long)]
        input: Vec<PathBuf>,
        /// auto (sphere for equirectangular maps, hemisphere for matcaps and for samples with z >= 0), sphere,
        /// hemisphere.
        #[arg(long, default_value = "auto")]
        domain: String,
        /// Output folder.
        #[arg(long, default_value = "survey")]
        out: PathBuf,
        /// Shorter sweeps (degrees 0..=5, 1..=3 components) and timing.
        #[arg(long)]
        quick: bool,
        /// Compare only these representations (basis families or lobe names; repeatable).
        #[arg(long = "family")]
        families: Vec<String>,
        /// Seed of the EM initializations.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The contact sheet shows each representation at the size closest to this many floats.
        #[arg(long, default_value_t = 16)]
        sheet_floats: usize,
        /// Mixture amplitudes after EM: amplitudes (non-negative least squares against the scene) or none (EM's).
        #[arg(long, default_value = "amplitudes")]
        refine: String,
        /// EM settings of the mixture rows (defaults: those of `SurveyOptions`).
        #[command(flatten)]
        em: SurveyEmArgs,
        /// Layout of image inputs.
        #[command(flatten)]
        layout: LayoutArgs,
    },
    /// Evaluate every function of a basis family up to a degree at one direction.
    Basis {
        /// Family: sh, hsh, hbasis, h4, h6, zernike, makhotkin, makhotkin-orthogonal, makhotkin-modified.
        name: String,
        /// Highest degree l (h4 and h6 have a fixed degree, 1 and 2, which is the default for them).
        #[arg(long)]
        degree: Option<u32>,
        /// Direction as X,Y,Z (any finite nonzero vector; it is normalized).
        #[arg(long, allow_hyphen_values = true)]
        dir: String,
        /// Floating-point precision of the evaluation.
        #[arg(long, value_enum, default_value_t = Precision::F64)]
        precision: Precision,
        /// Evaluate through the batched SIMD kernels (`Basis::eval_batch`, what the Python `Basis.eval`
        /// runs) instead of the scalar code; the two may differ in the last bits (fused multiply-adds).
        #[arg(long)]
        batched: bool,
    },
    /// Fit a basis to an image (.exr, .hdr) or a samples CSV (columns x,y,z,value, optionally g,b and weight);
    /// or, with --max-rmse, pick the smallest representation that meets an error target.
    Fit {
        /// Input file: equirectangular or matcap image, or samples CSV. Several inputs (repeat --input, or give
        /// a folder of .exr, .hdr, .png and .csv files) are fitted together, one model each in the --out folder, and
        /// a summary is printed.
        #[arg(long, required = true, num_args = 1..)]
        input: Vec<PathBuf>,
        /// Basis family (not with --max-rmse), or sg: the fixed-lobe spherical Gaussian basis (--degree = lobes).
        #[arg(long)]
        basis: Option<String>,
        /// Model selection: the largest accepted error (of --metric, on the luminance).
        #[arg(long, allow_hyphen_values = true)]
        max_rmse: Option<f64>,
        /// With --max-rmse: rmse, relative-rmse, or ssim (then the target bounds 1 - SSIM).
        #[arg(long, default_value = "rmse")]
        metric: String,
        /// With --max-rmse: the candidates (basis families or lobe names; repeatable); default all.
        #[arg(long = "family")]
        families: Vec<String>,
        /// With --max-rmse: auto, sphere or hemisphere.
        #[arg(long, default_value = "auto")]
        domain: String,
        /// With --max-rmse: seed of the EM initializations.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Degree (h4 and h6 have a fixed one); for sg the number of lobes.
        #[arg(long)]
        degree: Option<u32>,
        /// projection (orthonormal families only) or lsq.
        #[arg(long, default_value = "lsq")]
        method: String,
        /// SH window: none, hann, lanczos, sloan (strength solved for a non-negative result), sloan:LAMBDA.
        #[arg(long, default_value = "none")]
        window: String,
        /// Tikhonov weight λ >= 0 (least squares).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        regularization: f64,
        /// Layout of an image input.
        #[command(flatten)]
        layout: LayoutArgs,
        /// Model file to write (with several inputs: the folder of their models, created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// Fit a mixture of lobes by Expectation-Maximization to a samples CSV (x,y,z,value, optional weight) or an image.
    Em {
        /// Input: samples CSV or environment map (negative pixels are clamped to 0, with a note).
        #[arg(long)]
        input: PathBuf,
        /// Lobe: cosine, cosine-aniso, beckmann, beckmann-aniso, vmf, gaussian-a.
        #[arg(long)]
        lobe: String,
        /// A count, or auto (chosen by BIC up to --max-components).
        #[arg(long, default_value = "auto")]
        components: String,
        /// Cap for --components auto.
        #[arg(long, default_value_t = 8)]
        max_components: usize,
        /// Amplitudes after EM: amplitudes (non-negative least squares against the input's values, the best
        /// function for the fitted lobes) or none (EM's own, the best density).
        #[arg(long, default_value = "amplitudes")]
        refine: String,
        /// Seed of the deterministic initialization.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Layout of an image input.
        #[command(flatten)]
        layout: LayoutArgs,
        /// Mixture model file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw directions from a mixture model: CSV x,y,z,pdf on stdout.
    Sample {
        /// Mixture model file.
        #[arg(long)]
        model: PathBuf,
        /// Number of directions.
        #[arg(short = 'n')]
        n: usize,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Evaluate a model at one direction.
    Eval {
        /// Model file.
        #[arg(long)]
        model: PathBuf,
        /// Direction X,Y,Z.
        #[arg(long, allow_hyphen_values = true)]
        dir: String,
    },
    /// Shader code (WGSL, GLSL, GLSL ES, HLSL) of a basis family (an evaluation and a reconstruction function,
    /// coefficients from a uniform buffer), of a model file (coefficients or mixture baked in), or of a lobe
    /// mixture read from a uniform buffer (--lobe); see docs/SHADERS.md.
    Shader {
        /// Basis family: sh, hsh, hbasis, h4, h6, zernike, makhotkin, makhotkin-orthogonal, makhotkin-modified.
        #[arg(long)]
        family: Option<String>,
        /// Degree 0..=10 (h4 and h6 have a fixed degree, 1 and 2, which is the default for them).
        #[arg(long)]
        degree: Option<u32>,
        /// wgsl, glsl (4.50), glsl-es (3.00) or hlsl.
        #[arg(long)]
        lang: String,
        /// f32, or f16 (WGSL f16, GLSL float16_t, GLSL ES mediump, HLSL min16float; bases only).
        #[arg(long, default_value = "f32")]
        precision: String,
        /// A model file (basis or mixture): its coefficients or lobes baked in as constants.
        #[arg(long)]
        model: Option<PathBuf>,
        /// A lobe mixture read from a uniform buffer: cosine, cosine-aniso, beckmann, beckmann-aniso, vmf, gaussian-a.
        #[arg(long)]
        lobe: Option<String>,
        /// With --lobe: the number of components.
        #[arg(long)]
        components: Option<usize>,
        /// Channels of the reconstruction read from a uniform buffer (1 to 4).
        #[arg(long, default_value_t = 1)]
        channels: usize,
        /// WGSL bind group of the uniform buffer.
        #[arg(long, default_value_t = 0)]
        group: u32,
        /// Binding (HLSL register b) of the uniform buffer.
        #[arg(long, default_value_t = 0)]
        binding: u32,
        /// Also emit the gradient function (values and surface gradients, `sfr_F_gradient`; bases only).
        #[arg(long)]
        gradient: bool,
        /// Write the code to this file (atomically) instead of stdout.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Rotate a basis model: g(w) = f(R^-1 w). Exact for sh and for rotations about z; other rotations of a
    /// hemispherical family are a least-squares reprojection (f taken as 0 where R^-1 w is below the horizon),
    /// reported with its relative residual.
    Rotate {
        /// Basis model file.
        #[arg(long)]
        model: PathBuf,
        /// Rotation as a quaternion W,X,Y,Z (normalized).
        #[arg(long, allow_hyphen_values = true)]
        quat: Option<String>,
        /// Rotation as Euler angles A,B,C in degrees: R = Rz(A) Ry(B) Rz(C).
        #[arg(long, allow_hyphen_values = true)]
        euler: Option<String>,
        /// Model file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Convolve an sh model with a zonal kernel: cosine (irradiance), phong:N (normalized Phong lobe),
    /// vmf:K (von Mises-Fisher density of sharpness K).
    Convolve {
        /// Basis model file (sh).
        #[arg(long)]
        model: PathBuf,
        /// cosine, phong:N or vmf:K.
        #[arg(long)]
        kernel: String,
        /// Model file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Export an sh model's coefficients in another convention: orthonormal-cs (sfr's), orthonormal, 4pi,
    /// 4pi-cs, schmidt, schmidt-cs, sphericart, threejs (degree 2).
    Convert {
        /// Basis model file (sh).
        #[arg(long)]
        model: PathBuf,
        /// The target convention.
        #[arg(long)]
        to: String,
        /// JSON file to write (format sfr-sh-coefficients).
        #[arg(long)]
        out: PathBuf,
    },
    /// Render a model to an image (.exr, .hdr, .png).
    Render {
        /// Model file.
        #[arg(long)]
        model: PathBuf,
        /// Output image.
        #[arg(long)]
        out: PathBuf,
        /// Use this image's layout (size, projection, convention) and tone mapping.
        #[arg(long)]
        like: Option<PathBuf>,
        /// Layout of the --like image.
        #[command(flatten)]
        layout: LayoutArgs,
    },
}

/// The EM settings of the survey's mixture rows.
#[derive(clap::Args, Debug)]
struct SurveyEmArgs {
    /// Iteration cap of each EM fit.
    #[arg(long)]
    em_iterations: Option<usize>,
    /// EM fits at most this many samples (every k-th, its weight times k); errors are measured at every sample.
    #[arg(long)]
    em_samples: Option<usize>,
    /// EM convergence tolerance (relative change of the mean log-likelihood).
    #[arg(long)]
    em_tolerance: Option<f64>,
}

/// How an image input is laid out (shared by `fit`, `em`, `survey` and `render --like`); an error for a samples CSV.
#[derive(clap::Args, Debug)]
struct LayoutArgs {
    /// Image layout: auto (square = matcap, else equirect; the default), equirect, matcap.
    #[arg(long)]
    projection: Option<String>,
    /// Equirectangular convention: auto (.exr: blender, .hdr: radiance; the default), blender, radiance.
    #[arg(long)]
    convention: Option<String>,
    /// The image's up axis: z (the default) or y.
    #[arg(long)]
    up: Option<String>,
}

impl From<LayoutArgs> for fitting::Layout {
    fn from(a: LayoutArgs) -> Self {
        let given = [
            ("--projection", a.projection.is_some()),
            ("--convention", a.convention.is_some()),
            ("--up", a.up.is_some()),
        ]
        .into_iter()
        .filter_map(|(flag, on)| on.then_some(flag))
        .collect();
        fitting::Layout {
            projection: a.projection.unwrap_or_else(|| "auto".into()),
            convention: a.convention.unwrap_or_else(|| "auto".into()),
            up: a.up.unwrap_or_else(|| "z".into()),
            given,
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum Precision {
    F32,
    F64,
}

#[derive(Serialize)]
struct BasisOutput<V: Serialize> {
    basis: &'static str,
    degree: u32,
    precision: &'static str,
    index: Vec<(u32, i32)>,
    values: Vec<V>,
}

/// Parses `X,Y,Z` into the unit vector of three finite numbers, not all zero (`sfr_core::parse_direction`).
fn parse_dir(text: &str) -> Result<[f64; 3], String> {
    sfr_core::parse_direction(text).map_err(|e| e.to_string())
}

/// The values at one unit direction in the domain through [`Basis::eval_batch`].
fn eval_batched<T: sfr_core::BatchFloat>(basis: &Basis, u: [T; 3]) -> Result<Vec<T>, String> {
    let dirs =
        sfr_core::batch::UnitDirs::new(&u[..1], &u[1..2], &u[2..]).map_err(|e| e.to_string())?;
    let mut blocks = sfr_core::BasisBlocks::new();
    basis
        .eval_batch(&dirs, &mut blocks)
        .map_err(|e| e.to_string())?;
    let mut values = vec![T::default(); basis.len()];
    blocks.direction_into(0, &mut values);
    Ok(values)
}

fn basis_command(
    name: &str,
    degree: Option<u32>,
    dir: &str,
    precision: Precision,
    batched: bool,
) -> Result<String, String> {
    let family: Family = name
        .parse()
        .map_err(|e: sfr_core::UnknownFamily| e.to_string())?;
    let degree = degree
        .or(family.fixed_degree())
        .ok_or_else(|| format!("--degree is required for '{family}'"))?;
    let d = parse_dir(dir)?;
    let basis = Basis::new(family, degree).map_err(|e| e.to_string())?;
    let index: Vec<(u32, i32)> = basis.indices().collect();
    let json = match precision {
        Precision::F64 => {
            let values = if batched {
                eval_batched(
                    &basis,
                    sfr_core::direction_in_domain(family, d).map_err(|e| e.to_string())?,
                )?
            } else {
                let mut values = vec![0.0f64; basis.len()];
                basis.eval(d, &mut values).map_err(|e| e.to_string())?;
                values
            };
            serde_json::to_string(&BasisOutput {
                basis: family.name(),
                degree,
                precision: "f64",
                index,
                values,
            })
        }
        Precision::F32 => {
            // validated and normalized in f64 before it is rounded to f32, so that both precisions accept the same
            // directions (1e308,1e308,1e308 and 1e-320,0,0 are finite nonzero vectors)
            let u = sfr_core::direction_in_domain(family, d).map_err(|e| e.to_string())?;
            let values = if batched {
                eval_batched(&basis, u.map(|c| c as f32))?
            } else {
                let mut values = vec![0.0f32; basis.len()];
                basis
                    .eval_f32(u.map(|c| c as f32), &mut values)
                    .map_err(|e| e.to_string())?;
                values
            };
            serde_json::to_string(&BasisOutput {
                basis: family.name(),
                degree,
                precision: "f32",
                index,
                values,
            })
        }
    };
    json.map_err(|e| format!("cannot write JSON: {e}"))
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                return match io::print_stdout(e.to_string().trim_end()) {
                    Ok(()) => ExitCode::SUCCESS,
                    Err(message) => fail(&message),
                };
            }
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                eprint!("{e}");
                return ExitCode::from(2);
            }
            // one line: clap's first line names the problem (long values shortened)
            let text = e.to_string();
            eprintln!(
                "{}",
                io::one_line(text.lines().next().unwrap_or("error: invalid arguments"))
            );
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Basis {
            name,
            degree,
            dir,
            precision,
            batched,
        } => basis_command(&name, degree, &dir, precision, batched),
        Command::Survey {
            input,
            domain,
            out,
            quick,
            families,
            seed,
            sheet_floats,
            refine,
            em,
            layout,
        } => survey::survey_command(&survey::SurveyArgs {
            inputs: &input,
            domain: &domain,
            out: &out,
            quick,
            families: &families,
            seed,
            sheet_floats,
            refine: &refine,
            em_iterations: em.em_iterations,
            em_samples: em.em_samples,
            em_tolerance: em.em_tolerance,
            layout: layout.into(),
        }),
        Command::Fit {
            input,
            basis,
            max_rmse,
            metric,
            families,
            domain,
            seed,
            degree,
            method,
            window,
            regularization,
            layout,
            out,
        } => {
            let many = input.len() > 1 || input[0].is_dir();
            match (max_rmse, basis) {
                (Some(_), Some(_)) => Err(
                    "--basis and --max-rmse exclude each other (restrict a selection with --family)"
                        .into(),
                ),
                (Some(_), None) if many => Err(
                    "--max-rmse selects a representation for one input; give a single --input file"
                        .into(),
                ),
                (Some(target), None) => survey::select_command(&survey::SelectArgs {
                    input: &input[0],
                    target,
                    metric: &metric,
                    families: &families,
                    domain: &domain,
                    seed,
                    layout: layout.into(),
                    out: &out,
                }),
                (None, None) => Err("--basis is required (or --max-rmse to select one)".into()),
                (None, Some(basis)) => {
                    let args = fitting::FitArgs {
                        input: &input[0],
                        basis: &basis,
                        degree,
                        method: &method,
                        window: &window,
                        regularization,
                        layout: layout.into(),
                        out: &out,
                    };
                    if many {
                        probes::fit_many_command(&input, &args)
                    } else {
                        fitting::fit_command(&args)
                    }
                }
            }
        }
        Command::Eval { model, dir } => {
            parse_dir(&dir).and_then(|d| match io::read_model(&model)? {
                Model::Mixture(m) => mixture::eval_command(&m.mixture, d),
                Model::Basis(b) => fitting::eval_command(&fitted(&model, &b)?, d),
            })
        }
        Command::Em {
            input,
            lobe,
            components,
            max_components,
            refine,
            seed,
            layout,
            out,
        } => mixture::em_command(&mixture::EmArgs {
            input: &input,
            lobe: &lobe,
            components: &components,
            max_components,
            refine: &refine,
            seed,
            layout: layout.into(),
            out: &out,
        }),
        Command::Rotate {
            model,
            quat,
            euler,
            out,
        } => transform::rotate_command(&model, quat.as_deref(), euler.as_deref(), &out),
        Command::Convolve { model, kernel, out } => {
            transform::convolve_command(&model, &kernel, &out)
        }
        Command::Convert { model, to, out } => transform::convert_command(&model, &to, &out),
        Command::Sample { model, n, seed } => mixture::sample_command(&model, n, seed),
        Command::Shader {
            family,
            degree,
            lang,
            precision,
            model,
            lobe,
            components,
            channels,
            group,
            binding,
            gradient,
            out,
        } => shader::shader_command(&shader::ShaderArgs {
            family: family.as_deref(),
            degree,
            lang: &lang,
            precision: &precision,
            model: model.as_deref(),
            lobe: lobe.as_deref(),
            components,
            channels,
            group,
            binding,
            gradient,
            out: out.as_deref(),
        }),
        Command::Render {
            model,
            out,
            like,
            layout,
        } => fitting::check_render_out(&out, &model, like.as_deref())
            .and_then(|()| io::read_model(&model))
            .and_then(|m| match m {
                Model::Mixture(m) => {
                    mixture::render_command(&m.mixture, &out, like.as_deref(), layout.into())
                }
                Model::Basis(b) => fitting::render_command(
                    &fitted(&model, &b)?,
                    &out,
                    like.as_deref(),
                    layout.into(),
                ),
            }),
    };
    match result.and_then(|json| io::print_stdout(&json)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => fail(&message),
    }
}

/// The expansion of a basis model read from `path`.
fn fitted(path: &Path, model: &BasisModel) -> Result<FittedBasis, String> {
    model
        .to_fitted()
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Prints `error: MESSAGE` as one bounded line on stderr; the failure exit status.
fn fail(message: &str) -> ExitCode {
    eprintln!("error: {}", io::one_line(message));
    ExitCode::FAILURE
}

#[cfg(test)]
mod tests {
    use super::parse_dir;

    #[test]
    fn directions_parse() {
        assert_eq!(parse_dir("0, 0,1"), Ok([0.0, 0.0, 1.0]));
        assert!(parse_dir("1,2").is_err());
        assert!(parse_dir("1,x,2").is_err());
        assert!(parse_dir("nan,0,1").is_err());
        assert!(parse_dir("inf,0,1").is_err());
    }
}
