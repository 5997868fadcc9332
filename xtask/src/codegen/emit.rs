//! Turns a family's exact recurrences into straight-line Rust: no trigonometry, the azimuth from the complex
//! power `(x + i y)^m`, one `let` per recurrence step with every constant folded and printed so that it
//! round-trips, signs folded into `+`/`-`, and a count of the arithmetic it emitted.

use super::bases::{Arg, Azimuth, Chain, FamilySpec, Step};
use super::exact::{Surd, q};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::quote;

/// Floating-point type of an emitted evaluator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prec {
    /// `f32`, constants rounded once from the exact value to 24 bits.
    F32,
    /// `f64`, constants rounded once from the exact value to 53 bits.
    F64,
}

impl Prec {
    fn ty(self) -> TokenStream {
        match self {
            Prec::F32 => quote!(f32),
            Prec::F64 => quote!(f64),
        }
    }
    fn suffix(self) -> &'static str {
        match self {
            Prec::F32 => "f32",
            Prec::F64 => "f64",
        }
    }
    fn lit(self, v: f64) -> TokenStream {
        assert!(v.is_finite() && v >= 0.0);
        let lit = match self {
            Prec::F32 => Literal::f32_unsuffixed(v as f32),
            Prec::F64 => Literal::f64_unsuffixed(v),
        };
        quote!(#lit)
    }
    fn round(self, s: &Surd) -> f64 {
        s.round(match self {
            Prec::F32 => 24,
            Prec::F64 => 53,
        })
    }
}

/// Arithmetic emitted per direction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ops {
    /// Multiplications.
    pub mul: u32,
    /// Additions and subtractions.
    pub add: u32,
    /// Divisions.
    pub div: u32,
    /// Square roots.
    pub sqrt: u32,
    /// Fused multiply-adds (batched code only: `a * b ± c` contracted).
    pub fma: u32,
}

fn ident(name: &str) -> Ident {
    Ident::new(name, Span::call_site())
}

/// A value in the emitted code: a folded constant or a named variable.
#[derive(Clone, Debug)]
enum Val {
    Const(Surd),
    Var(String),
}

/// One product in a signed sum: an optional constant coefficient times variables / parenthesized sums.
struct Term {
    coef: Option<Surd>,
    factors: Vec<Factor>,
}

enum Factor {
    Var(String),
    Sum(Vec<Term>),
}

struct Emitter {
    prec: Prec,
    /// Batched code: values are lane vectors `V`, constants `V::splat(c)`, `a * b ± c` contracted to
    /// `V::mul_add` and friends, outputs go to `out.put(index, value)`.
    vector: bool,
    stmts: Vec<TokenStream>,
    /// Stores, emitted last in index order (contiguous stores keep LLVM's SLP vectorizer from gathering values
    /// across recurrence chains with shuffles).
    stores: Vec<(usize, TokenStream)>,
    ops: Ops,
}

impl Emitter {
    /// Renders a signed sum, counting its operations. Zero terms must not be passed.
    fn sum(&mut self, terms: &[Term]) -> TokenStream {
        if self.vector {
            self.vector_sum(terms)
        } else {
            self.scalar_sum(terms)
        }
    }

    /// A literal of the emitted type: `c` in scalar code, `V::splat(c)` in batched code (`negative`: `-c`).
    fn constant(&self, magnitude: f64, negative: bool) -> TokenStream {
        let lit = self.prec.lit(magnitude);
        let lit = if negative { quote!(-#lit) } else { lit };
        if self.vector {
            quote!(V::splat(tok, #lit))
        } else {
            lit
        }
    }

    /// The factors of one term as tokens, the constant first (its sign folded in when `fold_sign`), and
    /// whether a sign remains to be applied. Factors that are sums are rendered by [`Emitter::sum`].
    fn term_parts(&mut self, term: &Term, fold_sign: bool) -> (Vec<TokenStream>, bool) {
        let value = term.coef.as_ref().map(|c| self.prec.round(c));
        let mut negative = value.is_some_and(|v| v < 0.0);
        let mut parts = Vec::new();
        if let Some(v) = value
            && (v.abs() != 1.0 || term.factors.is_empty())
        {
            let fold = fold_sign && negative;
            parts.push(self.constant(v.abs(), fold));
            if fold {
                negative = false;
            }
        }
        for f in &term.factors {
            parts.push(match f {
                Factor::Var(v) => {
                    let v = ident(v);
                    quote!(#v)
                }
                Factor::Sum(inner) => {
                    let inner = self.sum(inner);
                    quote!((#inner))
                }
            });
        }
        (parts, negative)
    }

    /// Batched form of [`Emitter::scalar_sum`]. A sum whose first term is a product is one FMA with the rest
    /// of the sum as the addend: in the recurrences the first term holds the newest value (`α z p_{k-1}`) and
    /// the rest older ones (`γ p_{k-2}`). Such a step (a first term of a constant and two variables, a rest
    /// with a variable) is emitted as `mul_add(z · p_{k-1}, α, rest)`: the constant is the multiplicand,
    /// which AVX-512 reads as a broadcast memory operand, so the FMA reads two vector registers, not three.
    /// The form `(α z) · p_{k-1}` has one FMA of latency per step but ran slower at SH degree 8, f32,
    /// AVX-512 (the stores of the values seem to compete with three-source FMAs for register reads;
    /// `docs/SIMD.md`). Otherwise left to right, each later product term added by one FMA.
    fn vector_sum(&mut self, terms: &[Term]) -> TokenStream {
        fn product(parts: &[TokenStream]) -> TokenStream {
            parts
                .iter()
                .cloned()
                .reduce(|a, b| quote!(#a * #b))
                .expect("non-empty term")
        }
        let (parts, negative) = self.term_parts(&terms[0], true);
        let n = parts.len();
        if terms.len() >= 2 && n >= 2 {
            self.ops.mul += n as u32 - 2;
            self.ops.fma += 1;
            let rest = self.vector_sum(&terms[1..]);
            let (a, b) = if self.is_step(terms) {
                (product(&parts[1..]), &parts[0])
            } else {
                (product(&parts[..n - 1]), &parts[n - 1])
            };
            return if negative {
                quote!(V::neg_mul_add(#a, #b, #rest))
            } else {
                quote!(V::mul_add(#a, #b, #rest))
            };
        }
        self.ops.mul += n as u32 - 1;
        let first = product(&parts);
        let mut acc = if negative { quote!(-(#first)) } else { first };
        for term in &terms[1..] {
            let (parts, negative) = self.term_parts(term, false);
            let n = parts.len();
            acc = if n >= 2 {
                self.ops.mul += n as u32 - 2;
                self.ops.fma += 1;
                let (a, b) = (product(&parts[..n - 1]), &parts[n - 1]);
                if negative {
                    quote!(V::neg_mul_add(#a, #b, #acc))
                } else {
                    quote!(V::mul_add(#a, #b, #acc))
                }
            } else {
                self.ops.add += 1;
                let c = &parts[0];
                if negative {
                    quote!(#acc - #c)
                } else {
                    quote!(#acc + #c)
                }
            };
        }
        acc
    }

    /// A recurrence step `α z p_{k-1} + γ p_{k-2}`: two terms, the first a constant (not ±1) times two
    /// variables, the second with a variable (not a first step, whose rest is a constant). Its first product is
    /// formed as `(z p_{k-1}) α` in scalar and batched code alike, so that the code without FMA (scalar, SSE2,
    /// portable) rounds the same.
    fn is_step(&self, terms: &[Term]) -> bool {
        terms.len() == 2
            && terms[0].factors.len() == 2
            && terms[0]
                .coef
                .as_ref()
                .is_some_and(|c| self.prec.round(c).abs() != 1.0)
            && !terms[1].factors.is_empty()
    }

    fn scalar_sum(&mut self, terms: &[Term]) -> TokenStream {
        let mut out = TokenStream::new();
        let step = self.is_step(terms);
        for (i, term) in terms.iter().enumerate() {
            let (mut parts, negative) = self.term_parts(term, false);
            if i == 0 && step {
                parts.rotate_left(1);
            }
            self.ops.mul += parts.len() as u32 - 1;
            let product = parts
                .into_iter()
                .reduce(|a, b| quote!(#a * #b))
                .expect("non-empty term");
            out = match (i, negative) {
                (0, false) => product,
                (0, true) => quote!(-#product),
                (_, false) => {
                    self.ops.add += 1;
                    quote!(#out + #product)
                }
                (_, true) => {
                    self.ops.add += 1;
                    quote!(#out - #product)
                }
            };
        }
        out
    }

    fn let_sum(&mut self, name: &str, terms: &[Term]) {
        let rhs = self.sum(terms);
        let name = ident(name);
        self.stmts.push(quote!(let #name = #rhs;));
    }

    fn store(&mut self, index: usize, terms: &[Term]) {
        let rhs = self.sum(terms);
        let i = Literal::usize_unsuffixed(index);
        if self.vector {
            // batched code hands each value on where it is computed
            self.stmts.push(quote!(out.put(#i, #rhs);));
        } else {
            self.stores.push((index, quote!(out[#i] = #rhs;)));
        }
    }
}

impl Emitter {
    /// Batched code: hands the sink the pair `value · cos`, `value · sin` of one order as
    /// `out.put_pair(cos_index, sin_index, value, cos, sin)` (the materializing sink forms both products, the
    /// reconstructing one sums `value` times the coefficients and multiplies by `cos` and `sin` once per
    /// order, in `out.end_order`). False (nothing emitted) in scalar code and where `value` is ±1.
    fn pair(
        &mut self,
        cos_index: usize,
        sin_index: usize,
        value: &Val,
        cos: &str,
        sin: &str,
    ) -> bool {
        if !self.vector {
            return false;
        }
        let r = match value {
            Val::Const(c) => {
                let v = self.prec.round(c);
                if v.abs() == 1.0 {
                    return false;
                }
                self.constant(v.abs(), v < 0.0)
            }
            Val::Var(v) => {
                let v = ident(v);
                quote!(#v)
            }
        };
        // the two products of the materializing sink
        self.ops.mul += 2;
        let (ic, is) = (
            Literal::usize_unsuffixed(cos_index),
            Literal::usize_unsuffixed(sin_index),
        );
        let (c, s) = (ident(cos), ident(sin));
        self.stmts.push(quote!(out.put_pair(#ic, #is, #r, #c, #s);));
        true
    }
}

fn var(name: &str) -> Factor {
    Factor::Var(name.to_owned())
}

fn term(coef: Option<Surd>, factors: Vec<Factor>) -> Term {
    Term { coef, factors }
}

/// `value * extra...` as a term.
fn times(value: &Val, extra: &[&str]) -> Term {
    let factors: Vec<Factor> = extra.iter().map(|v| var(v)).collect();
    match value {
        Val::Const(c) => term(Some(c.clone()), factors),
        Val::Var(v) => term(None, std::iter::once(var(v)).chain(factors).collect()),
    }
}

/// The recurrence variable of a chain after deciding whether to substitute it into `z`.
fn chain_arg(chain: &Chain) -> (Arg, Vec<Step>) {
    let betas_zero = chain.steps.iter().all(|s| s.beta.is_zero());
    let (a, b) = match &chain.arg {
        Arg::Z => return (Arg::Z, chain.steps.clone()),
        Arg::Shifted if betas_zero && chain.steps.len() > 1 => {
            return (Arg::Shifted, chain.steps.clone());
        }
        Arg::Affine(a, b) if betas_zero && chain.steps.len() > 1 => {
            return (Arg::Affine(a.clone(), b.clone()), chain.steps.clone());
        }
        Arg::Shifted => (Surd::rational(q(2)), Surd::rational(q(-1))),
        Arg::Affine(a, b) => (a.clone(), b.clone()),
    };
    // (α (a z + b) + β) = (α a) z + (α b + β)
    let steps = chain
        .steps
        .iter()
        .map(|s| Step {
            alpha: &s.alpha * &a,
            beta: &(&s.alpha * &b) + &s.beta,
            gamma: s.gamma.clone(),
        })
        .collect();
    (Arg::Z, steps)
}

/// The statements of one evaluator (scalar or batched), their operation count, and the parameter names
/// (`_x` where unused).
struct Body {
    stmts: Vec<TokenStream>,
    ops: Ops,
    params: [Ident; 3],
}

fn body(spec: &FamilySpec, degree: u32, prec: Prec, vector: bool) -> Body {
    let mut e = Emitter {
        prec,
        vector,
        stmts: Vec::new(),
        stores: Vec::new(),
        ops: Ops::default(),
    };
    let chains: Vec<Chain> = spec
        .chains
        .iter()
        .filter(|c| c.m <= degree && c.outputs.iter().any(|&(_, l)| l <= degree))
        .map(|c| {
            let mut c = c.clone();
            c.outputs.retain(|&(_, l)| l <= degree);
            let kmax = c.outputs.iter().map(|&(k, _)| k).max().unwrap_or(0);
            c.steps.truncate(kmax);
            c
        })
        .collect();

    // Azimuthal complex powers of the prescaled (xs, ys).
    let (xs, ys) = if degree == 0 {
        ("x", "y")
    } else {
        match spec.azimuth {
            Azimuth::Plain => ("x", "y"),
            Azimuth::SqrtZOver1pZ | Azimuth::InvSqrt1pZ => {
                let one = e.constant(1.0, false);
                let rhs = if spec.azimuth == Azimuth::SqrtZOver1pZ {
                    quote!((z / (#one + z)).sqrt())
                } else {
                    quote!(#one / (#one + z).sqrt())
                };
                e.ops.add += 1;
                e.ops.div += 1;
                e.ops.sqrt += 1;
                e.stmts.push(quote!(let r = #rhs;));
                e.let_sum("xs", &[term(None, vec![var("x"), var("r")])]);
                e.let_sum("ys", &[term(None, vec![var("y"), var("r")])]);
                ("xs", "ys")
            }
            Azimuth::Unit if vector => {
                let (one, zero) = (e.constant(1.0, false), e.constant(0.0, false));
                e.ops.mul += 3;
                e.ops.fma += 1;
                e.ops.div += 1;
                e.ops.sqrt += 1;
                e.stmts.push(quote! {
                    // φ is undefined at the pole; take φ = 0 there (lane by lane).
                    let rho2 = V::mul_add(x, x, y * y);
                    let off_pole = V::gt(rho2, #zero);
                    let inv = #one / rho2.sqrt();
                    let xs = V::select(off_pole, x * inv, #one);
                    let ys = V::select(off_pole, y * inv, #zero);
                });
                ("xs", "ys")
            }
            Azimuth::Unit => {
                let (one, zero) = (prec.lit(1.0), prec.lit(0.0));
                e.ops.mul += 4;
                e.ops.add += 1;
                e.ops.div += 1;
                e.ops.sqrt += 1;
                e.stmts.push(quote! {
                    // φ is undefined at the pole; take φ = 0 there.
                    let rho2 = x * x + y * y;
                    let (xs, ys) = if rho2 > #zero {
                        let inv = #one / rho2.sqrt();
                        (x * inv, y * inv)
                    } else {
                        (#one, #zero)
                    };
                });
                ("xs", "ys")
            }
        }
    };
    if spec.sqrt_z {
        e.ops.sqrt += 1;
        e.stmts.push(quote!(let sz = z.sqrt();));
    }
    let sqrt_z = spec.sqrt_z;
    // the names of cos(mφ) and sin(mφ) (times √z where the family has it)
    let trig_name = |m: usize| -> (String, String) {
        match (sqrt_z, m) {
            (true, _) => (format!("cz{m}"), format!("sz{m}")),
            (false, 1) => (xs.to_owned(), ys.to_owned()),
            (false, _) => (format!("c{m}"), format!("s{m}")),
        }
    };
    // (x + i y)^m, one factor at a time (c_m = c_{m-1} x - s_{m-1} y), emitted through `upto`. Binary splitting
    // has fewer operations and a shorter dependency chain, but measured 15-20 % slower in f32 (LLVM's SLP
    // vectorizer packs it worse).
    let powers = |e: &mut Emitter, from: usize, upto: usize| {
        for m in from..=upto {
            let (c, s) = if m == 1 {
                (xs.to_owned(), ys.to_owned())
            } else {
                let (pc, ps) = if m == 2 {
                    (xs.to_owned(), ys.to_owned())
                } else {
                    (format!("c{}", m - 1), format!("s{}", m - 1))
                };
                let (c, s) = (format!("c{m}"), format!("s{m}"));
                let minus = Some(Surd::rational(q(-1)));
                e.let_sum(
                    &c,
                    &[
                        term(None, vec![var(&pc), var(xs)]),
                        term(minus, vec![var(&ps), var(ys)]),
                    ],
                );
                e.let_sum(
                    &s,
                    &[
                        term(None, vec![var(&pc), var(ys)]),
                        term(None, vec![var(&ps), var(xs)]),
                    ],
                );
                (c, s)
            };
            if sqrt_z {
                let (cz, szn) = trig_name(m);
                e.let_sum(&cz, &[term(None, vec![var(&c), var("sz")])]);
                e.let_sum(&szn, &[term(None, vec![var(&s), var("sz")])]);
            }
        }
    };
    // Scalar code computes every power up front. Batched code computes each just before the first chain of its
    // order: with all 2L powers live at once, the sums of the in-body reconstruction spill (32 vector
    // registers at AVX-512, 16 at AVX2).
    let mut emitted = 0;
    if !vector {
        powers(&mut e, 1, degree as usize);
        emitted = degree as usize;
    }
    let mut uses_t = false;
    let mut shifted_declared = false;
    for (ci, chain) in chains.iter().enumerate() {
        let m = chain.m;
        if m as usize > emitted {
            powers(&mut e, emitted + 1, m as usize);
            emitted = m as usize;
        }
        let single = chain.outputs.len() == 1
            && !chain.steps.is_empty()
            && matches!(chain.arg, Arg::Affine(..));
        let (arg, steps) = chain_arg(chain);
        let argname = match &arg {
            Arg::Z => "z".to_owned(),
            Arg::Shifted => {
                if !shifted_declared {
                    shifted_declared = true;
                    let (two, one) = (Surd::rational(q(2)), Surd::rational(q(-1)));
                    e.let_sum(
                        "u",
                        &[term(Some(two), vec![var("z")]), term(Some(one), vec![])],
                    );
                }
                "u".to_owned()
            }
            Arg::Affine(a, b) => {
                let l = chain.outputs[0].1;
                let name = format!("u{l}_{m}");
                e.let_sum(
                    &name,
                    &[
                        term(Some(a.clone()), vec![var("z")]),
                        term(Some(b.clone()), vec![]),
                    ],
                );
                name
            }
        };
        let name_of = |k: usize| -> String {
            if single {
                format!("p{}_{}_{}", chain.outputs[0].1, m, k)
            } else {
                let l = chain
                    .outputs
                    .iter()
                    .find(|&&(kk, _)| kk == k)
                    .map(|&(_, l)| l)
                    .expect("output");
                format!("p{l}_{m}")
            }
        };
        let mut vals: Vec<Val> = vec![Val::Const(chain.start.clone())];
        for (i, step) in steps.iter().enumerate() {
            let k = i + 1;
            let name = name_of(k);
            let prev = vals[k - 1].clone();
            let mut terms: Vec<Term> = Vec::new();
            match &prev {
                Val::Const(c1) => {
                    // linear in the argument
                    terms.push(term(Some(&step.alpha * c1), vec![var(&argname)]));
                    let mut constant = &step.beta * c1;
                    if k >= 2 {
                        match &vals[k - 2] {
                            Val::Const(c0) => constant = &constant + &(&step.gamma * c0),
                            Val::Var(_) => unreachable!("a constant never follows a variable"),
                        }
                    }
                    if !constant.is_zero() {
                        terms.push(term(Some(constant), vec![]));
                    }
                }
                Val::Var(p1) => {
                    if step.beta.is_zero() {
                        terms.push(term(Some(step.alpha.clone()), vec![var(&argname), var(p1)]));
                    } else {
                        let inner = vec![
                            term(Some(step.alpha.clone()), vec![var(&argname)]),
                            term(Some(step.beta.clone()), vec![]),
                        ];
                        terms.push(term(None, vec![Factor::Sum(inner), var(p1)]));
                    }
                    if !step.gamma.is_zero() {
                        match &vals[k - 2] {
                            Val::Const(c0) => terms.push(term(Some(&step.gamma * c0), vec![])),
                            Val::Var(p0) => {
                                terms.push(term(Some(step.gamma.clone()), vec![var(p0)]))
                            }
                        }
                    }
                }
            }
            e.let_sum(&name, &terms);
            vals.push(Val::Var(name));
        }
        // the H basis factor ((w0 + w1 z) / (1 + z))^{m/2}
        let scale = chain.scale.as_ref().map(|(w0, w1)| {
            uses_t = true;
            let l = chain.outputs[0].1;
            let v = format!("v{l}_{m}");
            let inner = vec![
                term(Some(w1.clone()), vec![var("z")]),
                term(Some(w0.clone()), vec![]),
            ];
            e.let_sum(&v, &[term(None, vec![Factor::Sum(inner), var("t")])]);
            let g = format!("g{l}_{m}");
            let mut factors: Vec<Factor> = (0..m / 2).map(|_| var(&v)).collect();
            if m % 2 == 1 {
                let root = format!("w{l}_{m}");
                let vi = ident(&v);
                let ri = ident(&root);
                e.stmts.push(quote!(let #ri = #vi.sqrt();));
                e.ops.sqrt += 1;
                factors.push(var(&root));
            }
            match factors.as_slice() {
                [Factor::Var(only)] => only.clone(),
                _ => {
                    e.let_sum(&g, &[term(None, factors)]);
                    g
                }
            }
        });
        for &(k, l) in &chain.outputs {
            let mut value = vals[k].clone();
            if let Some(g) = &scale {
                let name = format!("q{l}_{m}");
                e.let_sum(&name, &[times(&value, &[g])]);
                value = Val::Var(name);
            }
            if m == 0 {
                let extra: &[&str] = if spec.sqrt_z { &["sz"] } else { &[] };
                e.store((spec.index)(l, 0), &[times(&value, extra)]);
            } else {
                let (cos_index, sin_index) = if spec.trig_swapped {
                    ((spec.index)(l, -(m as i32)), (spec.index)(l, m as i32))
                } else {
                    ((spec.index)(l, m as i32), (spec.index)(l, -(m as i32)))
                };
                let (cos_name, sin_name) = trig_name(m as usize);
                if !e.pair(cos_index, sin_index, &value, &cos_name, &sin_name) {
                    e.store(cos_index, &[times(&value, &[&cos_name])]);
                    e.store(sin_index, &[times(&value, &[&sin_name])]);
                }
            }
        }
        // the sink folds the pairs of an order into its sums once the order's last chain is done
        if e.vector && m > 0 && chains.get(ci + 1).is_none_or(|next| next.m != m) {
            let (cos_name, sin_name) = trig_name(m as usize);
            let (c, s) = (ident(&cos_name), ident(&sin_name));
            e.stmts.push(quote!(out.end_order(#c, #s);));
        }
    }
    if uses_t {
        let one = e.constant(1.0, false);
        e.ops.add += 1;
        e.ops.div += 1;
        e.stmts.insert(0, quote!(let t = #one / (#one + z);));
    }

    e.stores.sort_by_key(|(i, _)| *i);
    let body: Vec<TokenStream> = e
        .stmts
        .into_iter()
        .chain(e.stores.into_iter().map(|(_, s)| s))
        .collect();
    let text: String = body.iter().map(ToString::to_string).collect();
    let used = |v: &str| {
        text.split(|c: char| !c.is_alphanumeric() && c != '_')
            .any(|w| w == v)
    };
    let param = |v: &str| {
        if used(v) {
            ident(v)
        } else {
            ident(&format!("_{v}"))
        }
    };
    Body {
        stmts: body,
        ops: e.ops,
        params: [param("x"), param("y"), param("z")],
    }
}

/// The statements of the scalar evaluator of `spec` at `degree` in order (`let name = expr;` and
/// `out[i] = expr;`), exactly as [`function`] emits them: the shader generator (`shader.rs`) translates them.
pub fn scalar_statements(spec: &FamilySpec, degree: u32, prec: Prec) -> Vec<TokenStream> {
    body(spec, degree, prec, false).stmts
}

/// Emits one evaluator: `fn {ident}{degree}_{prec}(x, y, z, out)`.
pub fn function(spec: &FamilySpec, degree: u32, prec: Prec) -> (TokenStream, Ops) {
    let Body {
        stmts: body,
        ops,
        params: [px, py, pz],
    } = self::body(spec, degree, prec, false);
    let count = (spec.count)(degree);
    let ty = prec.ty();
    let fname = ident(&format!("{}{}_{}", spec.ident, degree, prec.suffix()));
    let n = Literal::usize_unsuffixed(count);
    let doc = format!(
        " {} up to degree {degree}, `{}`: {count} values; {} mul, {} add, {} div, {} sqrt.",
        spec.name,
        prec.suffix(),
        ops.mul,
        ops.add,
        ops.div,
        ops.sqrt
    );
    let tokens = quote! {
        #[doc = #doc]
        #[inline(always)]
        pub(crate) fn #fname(#px: #ty, #py: #ty, #pz: #ty, out: &mut [#ty]) {
            let out = &mut out[..#n];
            #(#body)*
        }
    };
    (tokens, ops)
}

/// Emits one batched evaluator: the same expansion over lane vectors, as the body of
/// `impl Body<{prec}> for {Ident}{degree}` (`fn eval<V: Lanes<Elem = prec>, S: Sink<V>>(tok, x, y, z, out)`, `tok` the
/// instruction-set token that constants are broadcast with).
pub fn batch_impl(spec: &FamilySpec, degree: u32, prec: Prec) -> (TokenStream, Ops) {
    let Body {
        stmts,
        ops,
        params: [px, py, pz],
    } = body(spec, degree, prec, true);
    // the proof of the instruction set that every constant's broadcast takes
    let pt = ident(
        if stmts.iter().any(|s| s.to_string().contains("splat (tok ,")) {
            "tok"
        } else {
            "_tok"
        },
    );
    let count = (spec.count)(degree);
    let ty = prec.ty();
    let name = batch_type(spec, degree);
    let n = Literal::usize_unsuffixed(count);
    let doc = format!(
        " {} up to degree {degree}, `{}` lanes: {count} values; {} fma, {} mul, {} add, {} div, {} sqrt.",
        spec.name,
        prec.suffix(),
        ops.fma,
        ops.mul,
        ops.add,
        ops.div,
        ops.sqrt
    );
    let tokens = quote! {
        impl Body<#ty> for #name {
            const N: usize = #n;
            #[doc = #doc]
            #[inline(always)]
            fn eval<V: Lanes<Elem = #ty>, S: Sink<V>>(#pt: V::Token, #px: V, #py: V, #pz: V, out: &mut S) {
                #(#stmts)*
            }
        }
    };
    (tokens, ops)
}

/// The marker type of a batched evaluator: `Sh8` for `sh` degree 8.
pub fn batch_type(spec: &FamilySpec, degree: u32) -> Ident {
    let camel: String = spec
        .ident
        .split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
                .unwrap_or_default()
        })
        .collect();
    ident(&format!("{camel}{degree}"))
}
