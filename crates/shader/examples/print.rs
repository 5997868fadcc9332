//! Prints one family's shader code: `cargo run -p sfr-shader --example print -- hbasis 2 wgsl f16`.

use sfr_shader::{BasisShader, Coefficients};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.to_owned());
    let family: sfr_core::Family = arg(0, "sh").parse()?;
    let degree: u32 = arg(1, "2").parse()?;
    let shader = BasisShader::new(
        family,
        degree,
        arg(2, "wgsl").parse()?,
        arg(3, "f32").parse()?,
    )?;
    print!(
        "{}",
        shader.reconstruct(&Coefficients::Uniform {
            channels: 3,
            group: 0,
            binding: 0
        })?
    );
    Ok(())
}
