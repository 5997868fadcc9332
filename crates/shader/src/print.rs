//! The printers: one neutral program (plus the direction preamble) as a WGSL, GLSL or HLSL function.

use crate::program::{Expr, Func, Leaves, Stmt, parse, render};
use crate::{Lang, Precision, round_f16};

/// The scalar arithmetic type and the literal syntax of one language at one precision.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Style {
    pub(crate) lang: Lang,
    pub(crate) precision: Precision,
}

impl Style {
    /// The scalar type.
    pub(crate) fn scalar(self) -> &'static str {
        match (self.lang, self.precision) {
            (Lang::Wgsl, Precision::F32) => "f32",
            (Lang::Wgsl, Precision::F16) => "f16",
            (Lang::Glsl, Precision::F32) => "float",
            (Lang::GlslEs, Precision::F32) => "highp float",
            (Lang::Glsl, Precision::F16) => "float16_t",
            (Lang::GlslEs, Precision::F16) => "mediump float",
            (Lang::Hlsl, Precision::F32) => "float",
            (Lang::Hlsl, Precision::F16) => "min16float",
        }
    }

    /// The vector type of `n` (2..=4) components.
    pub(crate) fn vector(self, n: usize) -> String {
        match (self.lang, self.precision) {
            (Lang::Wgsl, _) => format!("vec{n}<{}>", self.scalar()),
            (Lang::Glsl, Precision::F32) => format!("vec{n}"),
            (Lang::GlslEs, Precision::F32) => format!("highp vec{n}"),
            (Lang::Glsl, Precision::F16) => format!("f16vec{n}"),
            (Lang::GlslEs, Precision::F16) => format!("mediump vec{n}"),
            (Lang::Hlsl, _) => format!("{}{n}", self.scalar()),
        }
    }

    /// The type of a value of `channels` components (the scalar for one).
    pub(crate) fn value_type(self, channels: usize) -> String {
        if channels == 1 {
            self.scalar().to_owned()
        } else {
            self.vector(channels)
        }
    }

    /// A constant: `value` rounded once to the precision, printed so that the compiler reads it back exactly.
    pub(crate) fn literal(self, value: f64) -> String {
        let rounded = match self.precision {
            Precision::F32 => value as f32,
            // every f16 value is an f32 value: its shortest f32 text reads back as that f16
            Precision::F16 => round_f16(value) as f32,
        };
        let mut text = format!("{}", rounded.abs());
        if !text.contains('.') && !text.contains('e') {
            text.push_str(".0");
        }
        if rounded < 0.0 {
            text.insert(0, '-');
        }
        let suffix = match (self.lang, self.precision) {
            (Lang::Wgsl, Precision::F32) => "f",
            (Lang::Wgsl, Precision::F16) => "h",
            (Lang::Glsl, Precision::F16) => "hf",
            _ => "",
        };
        text + suffix
    }

    /// `value` converted from a 32-bit float expression to the scalar type.
    pub(crate) fn convert_f32(self, e: &str) -> String {
        match (self.lang, self.precision) {
            (_, Precision::F32) | (Lang::GlslEs, _) => e.to_owned(),
            (Lang::Wgsl, Precision::F16) => format!("f16({e})"),
            (Lang::Glsl, Precision::F16) => format!("float16_t({e})"),
            (Lang::Hlsl, Precision::F16) => format!("min16float({e})"),
        }
    }

    /// `vector` converted from 32-bit floats to the vector type of `n` components.
    pub(crate) fn convert_f32_vector(self, n: usize, e: &str) -> String {
        match (self.lang, self.precision) {
            (_, Precision::F32) | (Lang::GlslEs, _) => e.to_owned(),
            (Lang::Wgsl, Precision::F16) => format!("vec{n}<f16>({e})"),
            (Lang::Glsl, Precision::F16) => format!("f16vec{n}({e})"),
            (Lang::Hlsl, Precision::F16) => format!("min16float{n}({e})"),
        }
    }

    /// A local declaration: `let name = e;` (WGSL) or `type name = e;`.
    pub(crate) fn let_(self, name: &str, e: &str) -> String {
        match self.lang {
            Lang::Wgsl => format!("let {name} = {e};"),
            _ => format!("{} {name} = {e};", self.scalar()),
        }
    }

    /// One neutral expression in this language.
    pub(crate) fn expr(self, text: &'static str) -> String {
        let e: Expr = parse(text).unwrap_or_else(|err| panic!("generated program: {err}"));
        render(&e, &self)
    }

    /// Neutral statements as lines of this language: locals declared, outputs stored into `array[i]`.
    pub(crate) fn stmts(self, stmts: &[Stmt], array: &str, indent: &str) -> String {
        let mut out = String::new();
        for s in stmts {
            let line = match *s {
                Stmt::Let(name, e) => self.let_(name, &self.expr(e)),
                Stmt::Out(i, e) => format!("{array}[{i}] = {};", self.expr(e)),
            };
            out.push_str(indent);
            out.push_str(&line);
            out.push('\n');
        }
        out
    }
}

impl Leaves for Style {
    fn num(&self, value: f64) -> String {
        self.literal(value)
    }
    fn var(&self, name: &str) -> String {
        name.to_owned()
    }
    fn call(&self, func: Func, args: &[String]) -> String {
        match func {
            Func::Sqrt => format!("sqrt({})", args[0]),
            Func::Exp => format!("exp({})", args[0]),
            Func::Log => format!("log({})", args[0]),
            Func::Cos => format!("cos({})", args[0]),
            Func::Sin => format!("sin({})", args[0]),
            Func::Clamp => format!("clamp({}, {}, {})", args[0], args[1], args[2]),
            Func::Max => format!("max({}, {})", args[0], args[1]),
            Func::IfPos => {
                let zero = self.literal(0.0);
                match self.lang {
                    Lang::Wgsl => format!("select({}, {}, {} > {zero})", args[2], args[1], args[0]),
                    _ => format!("(({}) > {zero} ? ({}) : ({}))", args[0], args[1], args[2]),
                }
            }
        }
    }
}
