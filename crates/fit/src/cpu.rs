//! CPU state hygiene around third-party SIMD code.
//!
//! faer's AVX-512 kernels (used by the least-squares fit) return with the upper halves of the vector registers
//! still in use. Until something clears them, every legacy-SSE instruction on that thread pays a transition
//! penalty: `cargo run --release -p sfr-fit --example vector_state` times glibc's `exp` before and after a
//! degree-5 least-squares fit; with the call below removed from `fit.rs` it printed 4.75 ns and 142 ns on the
//! development machine (an Intel Xeon with AVX-512); `sfr survey --family sh --family vmf --domain sphere` then
//! reported 154 ns instead of 11 ns for one vMF lobe (the `eval_ns` of its rows after the SH fits). Threads
//! created afterwards inherit the register state, so a fresh thread does not help. [`clean_vector_state`]
//! executes `vzeroupper`; the fit runs it right after each of its faer calls ([`faer_call`]), on the thread that
//! made the call (faer is built without its own thread pool, so its code runs only there). A test (`tests/tests/stability.rs`,
//! `least_squares_leaves_a_clean_vector_state`) reads the processor's in-use state (`xgetbv` with `ecx = 1`).

/// Clears the upper halves of the AVX registers (`vzeroupper`) on the calling thread, when the CPU has AVX.
pub(crate) fn clean_vector_state() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: `zero_upper` needs AVX, detected just above; `vzeroupper` only zeroes bits 128 and up of the
        // vector registers, which hold no live value across a function call in the Rust ABI.
        #[allow(
            unsafe_code,
            reason = "calling a target_feature function after feature detection"
        )]
        unsafe {
            zero_upper();
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn zero_upper() {
    std::arch::x86_64::_mm256_zeroupper();
}

/// [`clean_vector_state`] on the calling thread and on every thread of the current rayon pool.
/// `f()` (a call into faer), then [`clean_vector_state`] on the same thread: every faer call of the fit goes
/// through here, so no thread is left dirty and no other thread is disturbed.
pub(crate) fn faer_call<R>(f: impl FnOnce() -> R) -> R {
    let r = f();
    clean_vector_state();
    r
}
