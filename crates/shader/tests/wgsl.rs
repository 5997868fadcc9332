//! Every emitted WGSL program parses and validates with naga: 79 programs (9 families, degrees 0..=10, `h4`
//! and `h6` at their one degree) x {f32, f16} x {evaluation, uniform reconstruction, baked reconstruction, gradient},
//! each with a compute entry point calling it. The f32 GLSL 4.50 programs also go through naga's GLSL
//! front end and validator.

mod common;

use common::{KINDS, Kind, all_programs, module};
use naga::valid::{Capabilities, ValidationFlags, Validator};
use sfr_shader::{BasisShader, Lang, Precision};

fn validate(module: &naga::Module, what: &str, source: &str) {
    let mut validator = Validator::new(
        ValidationFlags::all(),
        Capabilities::SHADER_FLOAT16 | Capabilities::default(),
    );
    if let Err(e) = validator.validate(module) {
        panic!("{what} does not validate: {e:?}\n{source}");
    }
}

#[test]
fn every_wgsl_program_validates() {
    let mut count = 0;
    for (family, degree) in all_programs() {
        for precision in Precision::ALL {
            let shader = BasisShader::new(family, degree, Lang::Wgsl, precision).unwrap();
            for kind in KINDS {
                let source = module(&shader, Lang::Wgsl, precision, kind);
                let what = format!("{family} {degree} {precision} {kind:?}");
                let parsed = naga::front::wgsl::parse_str(&source)
                    .unwrap_or_else(|e| panic!("{what}: {}\n{source}", e.emit_to_string(&source)));
                validate(&parsed, &what, &source);
                count += 1;
            }
        }
    }
    eprintln!("validated {count} WGSL modules");
    assert_eq!(count, 79 * 2 * 4);
}

#[test]
fn every_f32_glsl_program_validates_in_naga() {
    let mut count = 0;
    for (family, degree) in all_programs() {
        let shader = BasisShader::new(family, degree, Lang::Glsl, Precision::F32).unwrap();
        for kind in KINDS {
            let source = module(&shader, Lang::Glsl, Precision::F32, kind);
            let what = format!("{family} {degree} GLSL {kind:?}");
            let mut frontend = naga::front::glsl::Frontend::default();
            let options = naga::front::glsl::Options::from(naga::ShaderStage::Compute);
            let parsed = frontend
                .parse(&options, &source)
                .unwrap_or_else(|e| panic!("{what}: {}\n{source}", e.emit_to_string(&source)));
            validate(&parsed, &what, &source);
            count += 1;
        }
    }
    eprintln!("validated {count} GLSL modules with naga");
    assert_eq!(count, 79 * 4);
}

/// The f32 constants arrive in naga's IR exactly as the Rust f32 evaluator has them: every f32 literal of
/// every evaluation module is the rounding of one of the program's f64 constants.
#[test]
fn wgsl_constants_are_exact() {
    let _ = Kind::Eval;
    for (family, degree) in all_programs() {
        let shader = BasisShader::new(family, degree, Lang::Wgsl, Precision::F32).unwrap();
        let source = shader.eval();
        let parsed = naga::front::wgsl::parse_str(&source).unwrap();
        let mut wanted: Vec<u32> = Vec::new();
        for stmt in shader.program().stmts {
            let (sfr_shader::program::Stmt::Let(_, e) | sfr_shader::program::Stmt::Out(_, e)) =
                stmt;
            collect(&sfr_shader::program::parse(e).unwrap(), &mut wanted);
        }
        let mut got: Vec<u32> = Vec::new();
        for (_, f) in parsed.functions.iter() {
            for (_, e) in f.expressions.iter() {
                if let naga::Expression::Literal(naga::Literal::F32(v)) = e {
                    got.push(v.abs().to_bits());
                }
            }
        }
        for g in &got {
            let v = f32::from_bits(*g);
            // literals of the preamble (0, 1); naga folds a negation into its literal: magnitudes compared
            assert!(
                wanted.contains(g) || v == 0.0 || v == 1.0,
                "{family} {degree}: naga read {v}, which no program constant rounds to"
            );
        }
        let distinct: std::collections::BTreeSet<u32> = wanted.iter().copied().collect();
        for w in distinct {
            assert!(
                got.contains(&w),
                "{family} {degree}: constant {} missing from naga's IR",
                f32::from_bits(w)
            );
        }
    }
}

fn collect(e: &sfr_shader::program::Expr, out: &mut Vec<u32>) {
    use sfr_shader::program::Expr;
    match e {
        Expr::Num(_, v) => out.push((*v as f32).abs().to_bits()),
        Expr::Var(_) => {}
        Expr::Neg(a) => collect(a, out),
        Expr::Bin(_, a, b) => {
            collect(a, out);
            collect(b, out);
        }
        Expr::Call(_, args) => args.iter().for_each(|a| collect(a, out)),
    }
}

/// Every mixture module (6 kinds x {baked scalar, baked colour, uniform colour}) validates.
#[test]
fn every_wgsl_mixture_validates() {
    let modules = common::mixture_modules(Lang::Wgsl);
    for (name, source) in &modules {
        let parsed = naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("{name}: {}\n{source}", e.emit_to_string(source)));
        validate(&parsed, name, source);
    }
    assert_eq!(modules.len(), 18);
}
