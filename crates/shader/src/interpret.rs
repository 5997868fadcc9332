//! The neutral programs run on the CPU: every operation in `f64`, rounded after each operation to the
//! shader's precision. For `+ - * /` and `sqrt` an `f64` result rounded to `f32` (or `f16`) is the correctly
//! rounded `f32` (`f16`) result (53 >= 2·24 + 2), so this is the arithmetic of an IEEE `f32` (`f16`) shader
//! without fused multiply-adds or flushed subnormals.

use crate::program::{BinOp, Expr, Func, ParseError, Program, Stmt, parse};
use std::collections::HashMap;

/// An expression with its names resolved to slots.
#[derive(Clone, Debug)]
enum Op {
    Num(f64),
    Slot(usize),
    Neg(Box<Op>),
    Bin(BinOp, Box<Op>, Box<Op>),
    Call(Func, Vec<Op>),
}

/// A program parsed once, ready to run many times ([`Compiled::run_rounded`], [`Compiled::run_f32`]).
#[derive(Clone, Debug)]
pub struct Compiled {
    /// `(slot or output, expression)`: a statement writes slot `s` (`Ok(s)`) or output `i` (`Err(i)`).
    stmts: Vec<(Result<usize, usize>, Op)>,
    slots: usize,
    inputs: usize,
    len: usize,
}

/// A name used before it is assigned (a generator bug).
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum CompileError {
    /// An expression did not parse.
    Parse(ParseError),
    /// A name with no earlier assignment.
    Unbound(&'static str),
    /// An output index at or past the program's length, or assigned twice, or never.
    Output(usize),
}

impl core::fmt::Display for CompileError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            CompileError::Parse(e) => write!(f, "{e}"),
            CompileError::Unbound(n) => write!(f, "name '{n}' is used before it is assigned"),
            CompileError::Output(i) => {
                write!(f, "output {i} is out of range, assigned twice or never")
            }
        }
    }
}

impl std::error::Error for CompileError {}

fn resolve(e: &Expr, names: &HashMap<&'static str, usize>) -> Result<Op, CompileError> {
    Ok(match e {
        Expr::Num(_, v) => Op::Num(*v),
        Expr::Var(n) => Op::Slot(*names.get(n).ok_or(CompileError::Unbound(n))?),
        Expr::Neg(a) => Op::Neg(Box::new(resolve(a, names)?)),
        Expr::Bin(op, a, b) => Op::Bin(
            *op,
            Box::new(resolve(a, names)?),
            Box::new(resolve(b, names)?),
        ),
        Expr::Call(f, args) => Op::Call(
            *f,
            args.iter()
                .map(|a| resolve(a, names))
                .collect::<Result<_, _>>()?,
        ),
    })
}

/// Parses and resolves `stmts` with `inputs` as the first slots; `len` outputs must each be assigned once.
pub(crate) fn compile(
    inputs: &[&'static str],
    stmts: &[Stmt],
    len: usize,
) -> Result<Compiled, CompileError> {
    let mut names: HashMap<&'static str, usize> = HashMap::new();
    for (i, n) in inputs.iter().enumerate() {
        names.insert(n, i);
    }
    let mut slots = inputs.len();
    let mut assigned = vec![false; len];
    let mut out = Vec::new();
    for s in stmts {
        match *s {
            Stmt::Let(name, text) => {
                let op = resolve(&parse(text).map_err(CompileError::Parse)?, &names)?;
                names.insert(name, slots);
                out.push((Ok(slots), op));
                slots += 1;
            }
            Stmt::Out(i, text) => {
                let i = usize::from(i);
                if i >= len || assigned[i] {
                    return Err(CompileError::Output(i));
                }
                assigned[i] = true;
                let op = resolve(&parse(text).map_err(CompileError::Parse)?, &names)?;
                out.push((Err(i), op));
            }
        }
    }
    if let Some(i) = assigned.iter().position(|a| !a) {
        return Err(CompileError::Output(i));
    }
    Ok(Compiled {
        stmts: out,
        slots,
        inputs: inputs.len(),
        len,
    })
}

impl Program {
    /// The program parsed and checked (every name bound before use, every output assigned once).
    ///
    /// ```
    /// let p = sfr_shader::program_of(sfr_core::Family::Sh, 2)?.compile()?;
    /// let mut out = [0.0f32; 9];
    /// p.run_f32([0.0, 0.0, 1.0], &mut out);
    /// assert!((out[6] - 0.6307831).abs() < 1e-6);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn compile(&self) -> Result<Compiled, CompileError> {
        compile(&["x", "y", "z"], self.stmts, self.len)
    }
}

fn eval(op: &Op, slots: &[f64], round: &dyn Fn(f64) -> f64) -> f64 {
    match op {
        Op::Num(v) => round(*v),
        Op::Slot(s) => slots[*s],
        Op::Neg(a) => -eval(a, slots, round),
        Op::Bin(o, a, b) => {
            let (a, b) = (eval(a, slots, round), eval(b, slots, round));
            round(match o {
                BinOp::Add => a + b,
                BinOp::Sub => a - b,
                BinOp::Mul => a * b,
                BinOp::Div => a / b,
            })
        }
        Op::Call(Func::Sqrt, a) => round(eval(&a[0], slots, round).sqrt()),
        Op::Call(Func::Max, a) => eval(&a[0], slots, round).max(eval(&a[1], slots, round)),
        // the GPU's transcendental functions are not correctly rounded either: f64 then rounded
        Op::Call(Func::Exp, a) => round(eval(&a[0], slots, round).exp()),
        Op::Call(Func::Log, a) => round(eval(&a[0], slots, round).ln()),
        Op::Call(Func::Cos, a) => round(eval(&a[0], slots, round).cos()),
        Op::Call(Func::Sin, a) => round(eval(&a[0], slots, round).sin()),
        Op::Call(Func::Clamp, a) => eval(&a[0], slots, round)
            .max(eval(&a[1], slots, round))
            .min(eval(&a[2], slots, round)),
        Op::Call(Func::IfPos, a) => {
            let (c, t, f) = (
                eval(&a[0], slots, round),
                eval(&a[1], slots, round),
                eval(&a[2], slots, round),
            );
            if c > 0.0 { t } else { f }
        }
    }
}

impl Compiled {
    /// How many values it writes.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it writes no values (never for a basis program).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Runs the program with every constant and every operation's result passed through `round` (the
    /// shader's precision, see the module docs); `inputs` in the order the program names them.
    /// Panics if `inputs` or `out` is shorter than the program needs.
    pub fn run_rounded(&self, inputs: &[f64], round: &dyn Fn(f64) -> f64, out: &mut [f64]) {
        let mut slots = vec![0.0; self.slots];
        for (s, v) in slots.iter_mut().zip(&inputs[..self.inputs]) {
            *s = round(*v);
        }
        for (target, op) in &self.stmts {
            let v = eval(op, &slots, round);
            match *target {
                Ok(s) => slots[s] = v,
                Err(i) => out[i] = v,
            }
        }
    }

    /// Runs the program in `f32` arithmetic. Panics if `out` is shorter than [`Compiled::len`].
    pub fn run_f32(&self, inputs: [f32; 3], out: &mut [f32]) {
        let mut wide = vec![0.0; self.len];
        self.run_rounded(&inputs.map(f64::from), &|v| v as f32 as f64, &mut wide);
        for (o, w) in out[..self.len].iter_mut().zip(&wide) {
            *o = *w as f32;
        }
    }
}

/// `v` rounded to the nearest IEEE binary16 value (ties to even; subnormals kept; beyond the largest finite
/// value, infinity), returned as an `f64`.
///
/// ```
/// assert_eq!(sfr_shader::round_f16(1.0 + 1.0 / 4096.0), 1.0);
/// assert_eq!(sfr_shader::round_f16(65520.0), f64::INFINITY);
/// assert_eq!(sfr_shader::round_f16(1e-8), 0.0);
/// ```
pub fn round_f16(v: f64) -> f64 {
    if !v.is_finite() || v == 0.0 {
        return v;
    }
    let a = v.abs();
    // exponent of a (a is normal in f64 here), at least -14 (the subnormal range of f16)
    let e = (((a.to_bits() >> 52) & 0x7ff) as i32 - 1023).max(-14);
    let ulp = 2f64.powi(e - 10);
    let r = (a / ulp).round_ties_even() * ulp;
    let r = if r > 65504.0 { f64::INFINITY } else { r };
    r.copysign(v)
}
