//! What a fit decided and why, as data: [`EmEvent`], in the order the decisions were taken.
//!
//! Each event's `Display` is the one-line message that the CLI and the survey print and store.

use core::fmt;

/// A move proposed by the component-count search of [`Components::Auto`](crate::Components::Auto) or
/// [`refine_mixture`](crate::refine_mixture).
///
/// Serialized as an object whose `move` is `split` or `merge`, beside the move's fields.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "move", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Move {
    /// Split `component`, whose contribution to the negative log-likelihood was `contribution`.
    Split {
        /// Index of the component split.
        component: usize,
        /// Its contribution `-Σ a_s ln(w_i p_i(d_s))` to the negative log-likelihood.
        contribution: f64,
    },
    /// Merge `first` and `second`, whose responsibilities overlap by `overlap` (in `[0, 1]`).
    Merge {
        /// Index of the first component.
        first: usize,
        /// Index of the second component.
        second: usize,
        /// Overlap of the two components' responsibilities.
        overlap: f64,
    },
}

/// One decision of a fit, in order ([`EmResult::events`](crate::EmResult::events)).
///
/// ```
/// use sfr_em::{EmEvent, Move};
/// let e = EmEvent::MoveRejected { proposed: Move::Split { component: 2, contribution: 10.0 }, bic: 5.0, best_bic: 4.0 };
/// assert_eq!(e.to_string(), "split of component 2 rejected: BIC 5.000000e0 >= 4.000000e0");
/// ```
///
/// Serialized (serde) as an object whose `kind` is the variant's name in snake case, beside its fields: the
/// form the Python package hands out.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum EmEvent {
    /// More components were requested than samples have positive weight; at most `samples` are fitted.
    FewerSamplesThanComponents {
        /// Components requested.
        requested: usize,
        /// Samples of positive weight.
        samples: usize,
    },
    /// The samples have only `distinct` distinct directions, so only that many components are fitted.
    FewerDirectionsThanComponents {
        /// Components requested.
        requested: usize,
        /// Distinct directions (the components fitted).
        distinct: usize,
    },
    /// EM stopped at `iteration`: the log-likelihood had not risen by the tolerance in `window` iterations;
    /// the best model seen is kept.
    Stalled {
        /// The M-step at which EM stopped.
        iteration: usize,
        /// Iterations without progress that stop a run.
        window: usize,
    },
    /// `component` received no responsibility at `iteration` and was moved onto the worst-explained sample.
    Reseeded {
        /// The M-step.
        iteration: usize,
        /// Index of the component.
        component: usize,
        /// Index of the sample it was moved to.
        sample: usize,
        /// That sample's log-density under the model before the move.
        ln_p: f64,
    },
    /// `component` received no responsibility at `iteration`, with no reseed left; it was removed.
    Removed {
        /// The M-step.
        iteration: usize,
        /// Index of the component (before removal).
        component: usize,
    },
    /// Two components ended with the same lobe and were merged into `first`, now of weight `weight`.
    DuplicatesMerged {
        /// The component kept.
        first: usize,
        /// The component merged into it.
        second: usize,
        /// The merged component's weight.
        weight: f64,
    },
    /// The component-count search started from `components` components (from the given mixture when
    /// `given`, else from one).
    Start {
        /// Components at the start.
        components: usize,
        /// Whether they came from a given mixture ([`refine_mixture`](crate::refine_mixture)).
        given: bool,
        /// Weighted log-likelihood of the start after EM.
        log_likelihood: f64,
        /// Its BIC.
        bic: f64,
    },
    /// A move lowered the BIC from `bic_before` to `bic_after` and was kept.
    MoveAccepted {
        /// The move.
        accepted: Move,
        /// Components after it.
        components: usize,
        /// Weighted log-likelihood after it.
        log_likelihood: f64,
        /// The best BIC before the move.
        bic_before: f64,
        /// The BIC after it.
        bic_after: f64,
    },
    /// A move did not lower the BIC (`bic >= best_bic`) and was dropped.
    MoveRejected {
        /// The move.
        proposed: Move,
        /// The BIC after the move.
        bic: f64,
        /// The best BIC, which it did not beat.
        best_bic: f64,
    },
    /// The split phase stopped at `components`: no split lowered the BIC.
    NoSplitLowersBic {
        /// Components kept.
        components: usize,
    },
    /// The split phase stopped at its cap of `cap` components. `still_falling` holds the last split's BIC
    /// before and after when that split had lowered it: a higher cap would probably add components.
    StoppedAtCap {
        /// The cap.
        cap: usize,
        /// The last accepted split's (BIC before, BIC after), when the split that reached the cap lowered it.
        still_falling: Option<(f64, f64)>,
    },
    /// The merge phase kept `components`: no merge lowered the BIC.
    NoMergeLowersBic {
        /// Components kept.
        components: usize,
    },
    /// `component`'s sharpness `sharpness` ended at a limit of its range `[lo, hi]`.
    SharpnessAtLimit {
        /// Index of the component.
        component: usize,
        /// Its sharpness.
        sharpness: f64,
        /// Whether it is the upper limit (else the lower).
        upper: bool,
        /// The lower end of the range.
        lo: f64,
        /// The upper end of the range.
        hi: f64,
    },
}

impl fmt::Display for Move {
    /// The move as a noun phrase: `split component i (...)` or `merge of components i and j (overlap o)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Move::Split { component, .. } => write!(f, "split of component {component}"),
            Move::Merge {
                first,
                second,
                overlap,
            } => write!(
                f,
                "merge of components {first} and {second} (overlap {overlap:.3})"
            ),
        }
    }
}

impl fmt::Display for EmEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            EmEvent::FewerSamplesThanComponents { requested, samples } => write!(
                f,
                "{requested} components requested but only {samples} samples have positive weight; using at \
                 most {samples}"
            ),
            EmEvent::FewerDirectionsThanComponents {
                requested,
                distinct,
            } => write!(
                f,
                "the samples have only {distinct} distinct directions; fitting {distinct} components instead \
                 of {requested}"
            ),
            EmEvent::Stalled { iteration, window } => write!(
                f,
                "iteration {iteration}: stalled (the log-likelihood has not risen by the tolerance in {window} \
                 iterations); the best model seen is kept"
            ),
            EmEvent::Reseeded {
                iteration,
                component,
                sample,
                ln_p,
            } => write!(
                f,
                "iteration {iteration}: component {component} was empty; reseeded at sample {sample} (the worst \
                 explained, ln p = {ln_p:.3})"
            ),
            EmEvent::Removed {
                iteration,
                component,
            } => write!(
                f,
                "iteration {iteration}: component {component} was empty and the reseed budget is spent; removed"
            ),
            EmEvent::DuplicatesMerged {
                first,
                second,
                weight,
            } => write!(
                f,
                "components {first} and {second} coincide; merged (weight {weight:.4})"
            ),
            EmEvent::Start {
                components,
                given,
                log_likelihood,
                bic,
            } => {
                let from = if given { " from the given mixture" } else { "" };
                let noun = if components == 1 {
                    "component"
                } else {
                    "components"
                };
                write!(
                    f,
                    "start: {components} {noun}{from}, log-likelihood {log_likelihood:.6e}, BIC {bic:.6e}"
                )
            }
            EmEvent::MoveAccepted {
                accepted,
                components,
                log_likelihood,
                bic_before,
                bic_after,
            } => {
                match accepted {
                    Move::Split {
                        component,
                        contribution,
                    } => write!(
                        f,
                        "split component {component} (contribution {contribution:.4e} to -log-likelihood)"
                    )?,
                    Move::Merge {
                        first,
                        second,
                        overlap,
                    } => write!(
                        f,
                        "merged components {first} and {second} (overlap {overlap:.3})"
                    )?,
                }
                write!(
                    f,
                    ": {components} components, log-likelihood {log_likelihood:.6e}, BIC {bic_before:.6e} -> \
                     {bic_after:.6e}"
                )
            }
            EmEvent::MoveRejected {
                proposed,
                bic,
                best_bic,
            } => write!(f, "{proposed} rejected: BIC {bic:.6e} >= {best_bic:.6e}"),
            EmEvent::NoSplitLowersBic { components } => {
                write!(
                    f,
                    "stop at {components} components: no split lowers the BIC"
                )
            }
            EmEvent::StoppedAtCap {
                cap,
                still_falling: Some((from, to)),
            } => write!(
                f,
                "stop at the cap of {cap} components while the BIC still falls (the last split lowered it from \
                 {from:.6e} to {to:.6e}); a higher cap would probably add components"
            ),
            EmEvent::StoppedAtCap {
                cap,
                still_falling: None,
            } => write!(f, "stop at the cap of {cap} components"),
            EmEvent::NoMergeLowersBic { components } => {
                write!(f, "keep {components} components: no merge lowers the BIC")
            }
            EmEvent::SharpnessAtLimit {
                component,
                sharpness,
                upper,
                lo,
                hi,
            } => {
                let which = if upper { "upper" } else { "lower" };
                write!(
                    f,
                    "component {component}: sharpness {sharpness:e} ended at the {which} limit of [{lo:e}, {hi:e}]"
                )
            }
        }
    }
}
