//! `sfr rotate`, `sfr convolve`, `sfr convert`: a basis model in, a transformed model (or coefficient export)
//! out, through `sfr_core::{rotation, convolution, convention}`.

use serde_json::{Value, json};
use sfr_core::Family;
use sfr_core::convention::ShConvention;
use sfr_core::convolution::ZonalKernel;
use sfr_core::expansion::FittedBasis;
use sfr_core::rotation::{ShRotation, reproject_rotated};
use sfr_io::model::{BasisModel, Model};
use std::path::Path;

/// Reads a basis model (a mixture is refused, naming the command).
fn read_basis(model: &Path, command: &str) -> Result<(BasisModel, FittedBasis), String> {
    match crate::io::read_model(model)? {
        Model::Basis(b) => {
            let fitted = b
                .to_fitted()
                .map_err(|e| format!("{}: {e}", model.display()))?;
            Ok((b, fitted))
        }
        Model::Mixture(_) => Err(format!(
            "{}: '{command}' applies to basis models, not lobe mixtures",
            model.display()
        )),
    }
}

/// Finite numbers separated by commas, exactly `n` of them (named `flag` in errors).
fn parse_numbers(text: &str, n: usize, flag: &str, form: &str) -> Result<Vec<f64>, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != n {
        return Err(format!(
            "{flag} takes {form} ({n} numbers), got '{}'",
            crate::io::shorten(text, 60)
        ));
    }
    parts
        .iter()
        .map(|p| match p.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!(
                "{flag}: '{}' is not a finite number",
                crate::io::shorten(p, 60)
            )),
        })
        .collect()
}

/// The rotation of `--quat W,X,Y,Z` or `--euler A,B,C` (degrees, `R = Rz(A) Ry(B) Rz(C)`).
pub fn parse_rotation(quat: Option<&str>, euler: Option<&str>) -> Result<glam::DQuat, String> {
    match (quat, euler) {
        (Some(_), Some(_)) => Err("--quat and --euler exclude each other".into()),
        (None, None) => Err("a rotation is required: --quat W,X,Y,Z or --euler A,B,C".into()),
        (Some(q), None) => {
            let v = parse_numbers(q, 4, "--quat", "W,X,Y,Z")?;
            let q = glam::DQuat::from_xyzw(v[1], v[2], v[3], v[0]);
            let n = q.length();
            if n.is_nan() || n <= 1e-150 {
                return Err("--quat is the zero quaternion".into());
            }
            Ok(q / n)
        }
        (None, Some(e)) => {
            let v = parse_numbers(e, 3, "--euler", "A,B,C in degrees, R = Rz(A) Ry(B) Rz(C)")?;
            let [a, b, c] = [v[0], v[1], v[2]].map(f64::to_radians);
            Ok(glam::DQuat::from_rotation_z(a)
                * glam::DQuat::from_rotation_y(b)
                * glam::DQuat::from_rotation_z(c))
        }
    }
}

/// Writes `fitted` as a model derived from `source` (its fit record kept, metrics dropped: they described the
/// fit of the untransformed function).
fn write_derived(
    fitted: &FittedBasis,
    source: &BasisModel,
    model: &Path,
    operation: Value,
    out: &Path,
) -> Result<(), String> {
    let mut derived = BasisModel::from_fit(
        fitted,
        None,
        json!({"derived_from": model.display().to_string(), "operation": operation,
               "source_input": source.input}),
    );
    derived.fit = source.fit.clone();
    crate::io::write_file(out, |tmp| derived.save(tmp).map_err(|e| e.to_string()))
}

/// `sfr rotate`: exact for `sh` (Ivanic-Ruedenberg) and for rotations about z of every family; otherwise the
/// least-squares reprojection of a hemispherical family, with its residual in the report.
pub fn rotate_command(
    model: &Path,
    quat: Option<&str>,
    euler: Option<&str>,
    out: &Path,
) -> Result<String, String> {
    let q = parse_rotation(quat, euler)?;
    crate::io::Inputs::new([model]).check_output(out, "--out")?;
    let (source, mut fitted) = read_basis(model, "rotate")?;
    let family = fitted.basis().family();
    let degree = fitted.basis().degree();
    let about_z = q.x.abs() <= 1e-15 && q.y.abs() <= 1e-15;
    let (method, residual) = if family == Family::Sh {
        ShRotation::new(q, degree)
            .and_then(|r| r.apply_to(&mut fitted))
            .map_err(|e| e.to_string())?;
        ("exact", None)
    } else if about_z {
        // q = (cos(α/2), 0, 0, sin(α/2))
        let angle = 2.0 * q.z.atan2(q.w);
        fitted.rotate_about_pole(angle).map_err(|e| e.to_string())?;
        ("exact-pole", None)
    } else {
        let rep = reproject_rotated(&fitted, q).map_err(|e| e.to_string())?;
        fitted = rep.fitted;
        ("least-squares", Some(rep.relative_residual))
    };
    let quat = [q.w, q.x, q.y, q.z];
    write_derived(
        &fitted,
        &source,
        model,
        json!({"rotate": {"quat": quat, "method": method}}),
        out,
    )?;
    Ok(json!({
        "model": out.display().to_string(), "operation": "rotate", "basis": family.name(),
        "degree": degree, "quat": quat, "method": method, "relative_residual": residual,
    })
    .to_string())
}

/// The kernel of `--kernel cosine | phong:N | vmf:K` at `degree`.
pub fn parse_kernel(text: &str, degree: u32) -> Result<(ZonalKernel, Value), String> {
    let text = text.trim();
    let param = |rest: &str, name: &str| -> Result<f64, String> {
        rest.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                format!(
                    "--kernel {name}:X needs a finite number, not '{}'",
                    crate::io::shorten(rest, 60)
                )
            })
    };
    if text == "cosine" {
        return Ok((
            ZonalKernel::clamped_cosine(degree),
            json!({"kernel": "cosine"}),
        ));
    }
    if let Some(rest) = text.strip_prefix("phong:") {
        let n = param(rest, "phong")?;
        let k = ZonalKernel::phong(n, degree).map_err(|e| e.to_string())?;
        return Ok((k, json!({"kernel": "phong", "exponent": n})));
    }
    if let Some(rest) = text.strip_prefix("vmf:") {
        let kappa = param(rest, "vmf")?;
        let k = ZonalKernel::vmf(kappa, degree).map_err(|e| e.to_string())?;
        return Ok((k, json!({"kernel": "vmf", "kappa": kappa})));
    }
    Err(format!(
        "--kernel must be cosine, phong:N or vmf:K, not '{}'",
        crate::io::shorten(text, 60)
    ))
}

/// `sfr convolve`: an SH model convolved with a zonal kernel.
pub fn convolve_command(model: &Path, kernel: &str, out: &Path) -> Result<String, String> {
    crate::io::Inputs::new([model]).check_output(out, "--out")?;
    let (source, mut fitted) = read_basis(model, "convolve")?;
    let degree = fitted.basis().degree();
    let (k, record) = parse_kernel(kernel, degree)?;
    k.apply_to(&mut fitted).map_err(|e| e.to_string())?;
    write_derived(&fitted, &source, model, json!({"convolve": record}), out)?;
    Ok(json!({
        "model": out.display().to_string(), "operation": "convolve", "basis": fitted.basis().name(),
        "degree": degree, "kernel": record, "eigenvalues": k.eigenvalues(),
    })
    .to_string())
}

/// `sfr convert`: an SH model's coefficients in another library's convention, written as a JSON export
/// (`format: sfr-sh-coefficients`; not a model file, whose coefficients are always sfr's).
pub fn convert_command(model: &Path, to: &str, out: &Path) -> Result<String, String> {
    let convention: ShConvention = to
        .parse()
        .map_err(|e: sfr_core::convention::ConventionError| format!("--to: {e}"))?;
    crate::io::Inputs::new([model]).check_output(out, "--out")?;
    let (_, fitted) = read_basis(model, "convert")?;
    if fitted.basis().family() != Family::Sh {
        return Err(format!(
            "{}: conventions are defined for 'sh' models, not '{}'",
            model.display(),
            fitted.basis().family()
        ));
    }
    let mut coefficients = fitted.coefficients().to_vec();
    for c in &mut coefficients {
        convention.from_sfr(c).map_err(|e| e.to_string())?;
    }
    let index: Vec<(u32, i32)> = fitted.basis().indices().collect();
    let export = json!({
        "format": "sfr-sh-coefficients", "version": 1, "convention": convention.name(),
        "degree": fitted.basis().degree(), "channels": coefficients.len(), "index": index,
        "coefficients": coefficients, "derived_from": model.display().to_string(),
    });
    let text = serde_json::to_string_pretty(&export).map_err(|e| e.to_string())? + "\n";
    crate::io::write_text(out, &text)?;
    Ok(json!({
        "out": out.display().to_string(), "operation": "convert", "convention": convention.name(),
        "degree": fitted.basis().degree(), "channels": coefficients.len(),
    })
    .to_string())
}
