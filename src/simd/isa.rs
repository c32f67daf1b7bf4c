//! Which instruction set a batch's code runs on, and the one place that chooses between
//! the copies compiled for each (`dispatch!`).

use crate::simd::lanes::Lanes;

/// Runs per batch: 4 doubles fill an AVX2 register. 8 and 16 lanes were measured slower
/// per run (`cargo bench --bench core`: the stage keeps more values live than there are
/// registers).
pub const LANES: usize = 4;
/// A batch's numbers: one value per run of the batch.
pub type Batch = Lanes<LANES>;

/// The instruction set a batch step is compiled for. Both give the same bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The build's own target (baseline x86-64: SSE2, two lanes a register).
    Baseline,
    /// AVX2, chosen at run time where the CPU has it. (AVX-512 was measured too: no faster
    /// than AVX2 per step and 14 % slower over a whole campaign on the Xeon of
    /// `reports/bench.md`, so it is not used.) Not constructible outside this crate, so
    /// that the only way to it is [`Isa::available`] or [`Isa::detect`], which check the
    /// CPU: the dispatch to AVX2 code is unsafe on a CPU without it. Inside the crate it
    /// is written in two places only, both in this file: [`Isa::available`], after the
    /// CPU check, and the AVX2 copy of `dispatch!`, which is only
    /// reached from a value that already is `Avx2`.
    #[cfg(target_arch = "x86_64")]
    #[non_exhaustive]
    Avx2,
}

impl Isa {
    /// The widest this CPU has, or the one `ADCS_MC_ISA=baseline|avx2` names if the CPU
    /// has it (benchmarks compare them; the results are the same).
    /// Decided once per process.
    pub fn detect() -> Isa {
        static ISA: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *ISA.get_or_init(|| {
            let all = Isa::available();
            let wanted = std::env::var("ADCS_MC_ISA").ok();
            all.iter()
                .copied()
                .find(|i| wanted.as_deref() == Some(i.name()))
                .unwrap_or(*all.last().expect("baseline"))
        })
    }

    /// Every instruction set this CPU can run, narrowest first.
    pub fn available() -> Vec<Isa> {
        #[allow(unused_mut)]
        let mut v = vec![Isa::Baseline];
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            v.push(Isa::Avx2);
        }
        v
    }

    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => "avx2",
        }
    }
}

/// Runs a piece of code compiled for the instruction set `isa` names: the one way the
/// crate chooses between baseline and AVX2 code.
///
/// ```text
/// dispatch!(isa, |isa_in_body, a: &A, b: &mut B| -> R { body })
/// ```
///
/// expands, in a block of its own, to
/// - `fn for_isa(isa_in_body: Isa, a: &A, b: &mut B) -> R { body }`, `#[inline(always)]`:
///   the code, written once;
/// - `fn avx2(a: &A, b: &mut B) -> R { for_isa(Isa::Avx2, a, b) }` with
///   `#[target_feature(enable = "avx2")]`, so that `for_isa` and everything inlined into
///   it is compiled for AVX2 (x86-64 only);
/// - a `match isa` calling `for_isa(Isa::Baseline, ..)` or, on `Isa::Avx2`, `avx2(..)`.
///
/// The body receives the instruction set it is compiled for as a constant (name it, or
/// write `_`), so that the dispatches inside it (a group's step calling the batch step)
/// fold to the same copy instead of matching again. The arguments are passed by name: each
/// must be a local variable of that name at the call site, and the body sees only them and
/// the items in scope (it is a function, not a closure).
///
/// Code generation is that of the hand-written pairs it replaced: the baseline copy is
/// inlined into the caller; the AVX2 copy is a function of its own (a function with other
/// target features is not inlined into baseline code), into which the body is inlined.
/// What the body calls keeps its own pins: a callee that must stay out of line, or stay
/// baseline code, says `#[inline(never)]` itself (`BuiltinFsw::cycle`).
///
/// Safety: the AVX2 copy runs only when `isa` is `Isa::Avx2`, which only
/// [`Isa::available`] makes, after checking the CPU.
macro_rules! dispatch {
    ($isa:expr, |$isa_in_body:tt $(, $arg:ident : $ty:ty)* $(,)?| $(-> $ret:ty)? $body:block) => {{
        #[inline(always)]
        fn for_isa($isa_in_body: $crate::simd::Isa $(, $arg: $ty)*) $(-> $ret)? $body
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn avx2($($arg: $ty),*) $(-> $ret)? {
            for_isa($crate::simd::Isa::Avx2 $(, $arg)*)
        }
        match $isa {
            $crate::simd::Isa::Baseline => for_isa($crate::simd::Isa::Baseline $(, $arg)*),
            // SAFETY: `Isa::available` lists AVX2 only if this CPU has it, and nothing else
            // makes an `Isa::Avx2` from nothing.
            #[cfg(target_arch = "x86_64")]
            $crate::simd::Isa::Avx2 => unsafe { avx2($($arg),*) },
        }
    }};
}
pub(crate) use dispatch;
