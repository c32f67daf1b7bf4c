//! The number types: [`Real`] (`f64` or [`Lanes`]), its per-lane masks, the [`Lane`]
//! gather/scatter of structures generic over their number type, and the 3-vector [`V3`].
//! The rule they keep (the same IEEE-754 operations on every lane) is in [`crate::simd`].

use nalgebra::Vector3;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A real number of the integration step: `f64`, or `N` runs' values in [`Lanes`].
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A per-lane truth value.
    type Mask: Copy;
    fn splat(x: f64) -> Self;
    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    /// `self < 0` on each lane.
    fn is_negative(self) -> Self::Mask;
    /// `self != 0` on each lane (NaN is non-zero, as for `f64`).
    fn is_nonzero(self) -> Self::Mask;
    /// `self < o` on each lane (false where either is NaN, as for `f64`).
    fn lt(self, o: Self) -> Self::Mask;
    /// Both masks true, lane by lane.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// `f` applied to each lane's value (functions of the platform's libm, `exp` and the
    /// like, which have no lane-wise form that gives the same bits).
    fn map(self, f: impl Fn(f64) -> f64) -> Self;
    /// `a` where the mask is true, `b` elsewhere.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// The mask is true on some lane (work that no lane needs is skipped).
    fn any(m: Self::Mask) -> bool;
    /// The mask as one `bool` when there is one lane (`f64`): a choice between two
    /// structures is then one branch instead of a select per field.
    fn one(m: Self::Mask) -> Option<bool>;
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn is_negative(self) -> bool {
        self < 0.0
    }
    #[inline(always)]
    fn is_nonzero(self) -> bool {
        self != 0.0
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        f(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn one(m: bool) -> Option<bool> {
        Some(m)
    }
}

/// `N` values, one per run, operated on lane by lane. The loops below compile to packed
/// instructions (2 lanes a register with the baseline x86-64 target, 4 with AVX2 where
/// `crate::simd::dispatch!` selects it at run time). Aligned to 32 bytes, one AVX2
/// register of four lanes (64 made every four-lane value twice its size).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct Lanes<const N: usize>(pub [f64; N]);

macro_rules! lanewise_binary {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = [0.0; N];
                for i in 0..N {
                    r[i] = self.0[i] $op o.0[i];
                }
                Lanes(r)
            }
        }
    };
}
lanewise_binary!(Add, add, +);
lanewise_binary!(Sub, sub, -);
lanewise_binary!(Mul, mul, *);
lanewise_binary!(Div, div, /);

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = -self.0[i];
        }
        Lanes(r)
    }
}

/// A truth value per lane in the form vector compares produce and blends consume: all
/// bits set where true, none where false. (`[bool; N]` cost a conversion at every select.)
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct LaneMask<const N: usize>(pub [u64; N]);

impl<const N: usize> LaneMask<N> {
    #[inline(always)]
    fn of(b: bool) -> u64 {
        if b { u64::MAX } else { 0 }
    }
    /// Lane `i` as a `bool`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> bool {
        self.0[i] != 0
    }
}

impl<const N: usize> Real for Lanes<N> {
    type Mask = LaneMask<N>;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Lanes([x; N])
    }
    #[inline(always)]
    fn abs(self) -> Self {
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = self.0[i].abs();
        }
        Lanes(r)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = self.0[i].sqrt();
        }
        Lanes(r)
    }
    #[inline(always)]
    fn is_negative(self) -> LaneMask<N> {
        let mut m = [0; N];
        for i in 0..N {
            m[i] = LaneMask::<N>::of(self.0[i] < 0.0);
        }
        LaneMask(m)
    }
    #[inline(always)]
    fn is_nonzero(self) -> LaneMask<N> {
        let mut m = [0; N];
        for i in 0..N {
            m[i] = LaneMask::<N>::of(self.0[i] != 0.0);
        }
        LaneMask(m)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> LaneMask<N> {
        let mut m = [0; N];
        for i in 0..N {
            m[i] = LaneMask::<N>::of(self.0[i] < o.0[i]);
        }
        LaneMask(m)
    }
    #[inline(always)]
    fn and(a: LaneMask<N>, b: LaneMask<N>) -> LaneMask<N> {
        let mut m = [0; N];
        for i in 0..N {
            m[i] = a.0[i] & b.0[i];
        }
        LaneMask(m)
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = f(self.0[i]);
        }
        Lanes(r)
    }
    #[inline(always)]
    fn select(m: LaneMask<N>, a: Self, b: Self) -> Self {
        // `a` where the mask is set, `b` elsewhere: exactly one of the two. Tested on the
        // sign bit, which is all a blend instruction reads (`vblendvpd`), so the compiler can
        // use one where it had kept an and, an and-not and an or (-1.4 % instructions).
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = if (m.0[i] as i64) < 0 { a.0[i] } else { b.0[i] };
        }
        Lanes(r)
    }
    #[inline(always)]
    fn any(m: LaneMask<N>) -> bool {
        let mut acc = 0;
        for i in 0..N {
            acc |= m.0[i];
        }
        acc != 0
    }
    #[inline(always)]
    fn one(_: LaneMask<N>) -> Option<bool> {
        None
    }
}

/// A structure of numbers whose lane `i` can be written from, and read back as, the same
/// structure of `f64` (gathering runs into a batch and scattering the results).
pub trait Lane: Sized {
    type One;
    /// Every lane set to `v`.
    fn broadcast(v: &Self::One) -> Self;
    fn set_lane(&mut self, i: usize, v: &Self::One);
    fn lane(&self, i: usize) -> Self::One;
}

impl<const N: usize> Lane for Lanes<N> {
    type One = f64;
    #[inline(always)]
    fn broadcast(v: &f64) -> Self {
        Lanes([*v; N])
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: &f64) {
        self.0[i] = *v;
    }
    #[inline(always)]
    fn lane(&self, i: usize) -> f64 {
        self.0[i]
    }
}

/// A mask of `N` lanes ([`Real::Mask`] of [`Lanes`]), one truth value per run.
impl<const N: usize> Lane for LaneMask<N> {
    type One = bool;
    #[inline(always)]
    fn broadcast(v: &bool) -> Self {
        LaneMask([LaneMask::<N>::of(*v); N])
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: &bool) {
        self.0[i] = LaneMask::<N>::of(*v);
    }
    #[inline(always)]
    fn lane(&self, i: usize) -> bool {
        self.get(i)
    }
}

impl<T: Lane, const K: usize> Lane for [T; K] {
    type One = [T::One; K];
    #[inline(always)]
    fn broadcast(v: &Self::One) -> Self {
        std::array::from_fn(|k| T::broadcast(&v[k]))
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: &Self::One) {
        for (a, b) in self.iter_mut().zip(v) {
            a.set_lane(i, b);
        }
    }
    #[inline(always)]
    fn lane(&self, i: usize) -> Self::One {
        std::array::from_fn(|k| self[k].lane(i))
    }
}

/// Implements [`Lane`] for a struct generic over its number type, field by field.
macro_rules! lane_struct {
    ($name:ident { $($field:ident),* $(,)? }) => {
        impl<const N: usize> $crate::simd::lanes::Lane for $name<$crate::simd::lanes::Lanes<N>> {
            type One = $name<f64>;
            #[inline(always)]
            fn broadcast(v: &$name<f64>) -> Self {
                $name { $( $field: $crate::simd::lanes::Lane::broadcast(&v.$field), )* }
            }
            #[inline(always)]
            fn set_lane(&mut self, i: usize, v: &$name<f64>) {
                $( $crate::simd::lanes::Lane::set_lane(&mut self.$field, i, &v.$field); )*
            }
            #[inline(always)]
            fn lane(&self, i: usize) -> $name<f64> {
                $name { $( $field: $crate::simd::lanes::Lane::lane(&self.$field, i), )* }
            }
        }
    };
}
pub(crate) use lane_struct;

/// A 3-vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V3<T> {
    pub x: T,
    pub y: T,
    pub z: T,
}
lane_struct!(V3 { x, y, z });

// `add`, `sub` and `div` are lane-wise methods on values, kept as plain methods (no operator
// traits) so that step.rs reads as the same sequence of calls as the scalar reference.
#[allow(clippy::should_implement_trait)]
impl<T: Real> V3<T> {
    #[inline(always)]
    pub fn splat(v: [f64; 3]) -> Self {
        V3 {
            x: T::splat(v[0]),
            y: T::splat(v[1]),
            z: T::splat(v[2]),
        }
    }
    #[inline(always)]
    pub fn zero() -> Self {
        V3::splat([0.0; 3])
    }
    #[inline(always)]
    pub fn add(self, o: Self) -> Self {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    #[inline(always)]
    pub fn sub(self, o: Self) -> Self {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    #[inline(always)]
    pub fn scale(self, k: T) -> Self {
        V3 {
            x: self.x * k,
            y: self.y * k,
            z: self.z * k,
        }
    }
    /// nalgebra's order: `(a_y b_z - a_z b_y, a_z b_x - a_x b_z, a_x b_y - a_y b_x)`.
    #[inline(always)]
    pub fn cross(self, b: Self) -> Self {
        V3 {
            x: self.y * b.z - self.z * b.y,
            y: self.z * b.x - self.x * b.z,
            z: self.x * b.y - self.y * b.x,
        }
    }
    #[inline(always)]
    pub fn select(m: [T::Mask; 3], a: Self, b: Self) -> Self {
        V3 {
            x: T::select(m[0], a.x, b.x),
            y: T::select(m[1], a.y, b.y),
            z: T::select(m[2], a.z, b.z),
        }
    }
    #[inline(always)]
    pub fn select_all(m: T::Mask, a: Self, b: Self) -> Self {
        match T::one(m) {
            Some(m) => {
                if m {
                    a
                } else {
                    b
                }
            }
            None => V3::select([m; 3], a, b),
        }
    }
    /// nalgebra's 3-vector dot product: `(a_x b_x + a_y b_y) + a_z b_z`.
    #[inline(always)]
    pub fn dot(self, b: Self) -> T {
        self.x * b.x + self.y * b.y + self.z * b.z
    }
    /// nalgebra's 3-vector norm, `sqrt((x^2 + y^2) + z^2)`.
    #[inline(always)]
    pub fn norm(self) -> T {
        self.dot(self).sqrt()
    }
    /// Each component divided by `k` (nalgebra's `v / k`).
    #[inline(always)]
    pub fn div(self, k: T) -> Self {
        V3 {
            x: self.x / k,
            y: self.y / k,
            z: self.z / k,
        }
    }
    #[inline(always)]
    pub fn get(&self, i: usize) -> T {
        [self.x, self.y, self.z][i]
    }
}

impl From<&Vector3<f64>> for V3<f64> {
    #[inline(always)]
    fn from(v: &Vector3<f64>) -> Self {
        V3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<V3<f64>> for Vector3<f64> {
    #[inline(always)]
    fn from(v: V3<f64>) -> Self {
        Vector3::new(v.x, v.y, v.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane computes exactly what `f64` computes, signed zeros, infinities and
    /// subnormal inputs included (NaN results: any NaN).
    #[test]
    fn lanes_equal_f64_bit_for_bit() {
        let xs = [
            1.5,
            -0.0,
            0.0,
            -2.25,
            f64::MIN_POSITIVE,
            1e300,
            f64::NAN,
            f64::INFINITY,
        ];
        let ys = [3.0, 0.0, -0.0, 1e-300, 7.0, 1e300, 2.0, -1.0];
        let (a, b) = (Lanes(xs), Lanes(ys));
        let same = |l: Lanes<8>, f: &dyn Fn(f64, f64) -> f64| {
            for i in 0..8 {
                let (got, want) = (l.0[i], f(xs[i], ys[i]));
                // A NaN's sign and payload are not specified by IEEE-754 (the CPU and the
                // compiler's constant folding differ); any NaN marks the run diverged.
                if !(got.is_nan() && want.is_nan()) {
                    assert_eq!(got.to_bits(), want.to_bits(), "lane {i}");
                }
            }
        };
        same(a + b, &|x, y| x + y);
        same(a - b, &|x, y| x - y);
        same(a * b, &|x, y| x * y);
        same(a / b, &|x, y| x / y);
        same(-a, &|x, _| -x);
        same(a.abs(), &|x, _| x.abs());
        same(a.sqrt(), &|x, _| x.sqrt());
        same(Lanes::select(a.is_negative(), a, b), &|x, y| {
            if x < 0.0 { x } else { y }
        });
        same(Lanes::select(a.is_nonzero(), a, b), &|x, y| {
            if x != 0.0 { x } else { y }
        });
        same(Lanes::select(a.lt(b), a, b), &|x, y| {
            if x < y { x } else { y }
        });
        same(
            Lanes::select(Lanes::<8>::and(a.lt(b), b.is_nonzero()), a, b),
            &|x, y| if x < y && y != 0.0 { x } else { y },
        );
        same(a.map(f64::exp), &|x, _| x.exp());
        assert!(Lanes::<8>::any(a.is_negative()));
        assert!(!Lanes::<8>::any(Lanes([1.0; 8]).is_negative()));
        // A mask set lane by lane reads back lane by lane, and selects that lane only.
        let mut m = LaneMask::<8>::broadcast(&false);
        assert!(!Lanes::<8>::any(m));
        m.set_lane(3, &true);
        assert!(m.lane(3) && !m.lane(2) && Lanes::<8>::any(m));
        let picked = Lanes::select(m, Lanes([1.0; 8]), Lanes([-0.0; 8]));
        for i in 0..8 {
            assert_eq!(
                picked.0[i].to_bits(),
                if i == 3 {
                    1f64.to_bits()
                } else {
                    (-0f64).to_bits()
                }
            );
        }
    }

    /// The small-vector products repeat nalgebra's operations bit for bit (random vectors
    /// over many magnitudes, so that any reordering of a sum would show).
    #[test]
    fn vector_products_equal_nalgebra_bit_for_bit() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut v = || {
            let mut c = || rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-8..8));
            Vector3::new(c(), c(), c())
        };
        for _ in 0..10_000 {
            let (a, b) = (v(), v());
            let k = a.x;
            let (p, q) = (V3::<f64>::from(&a), V3::<f64>::from(&b));
            assert_eq!(p.dot(q).to_bits(), a.dot(&b).to_bits());
            assert_eq!(p.norm().to_bits(), a.norm().to_bits());
            let same = |x: V3<f64>, y: Vector3<f64>| {
                assert_eq!(
                    [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()],
                    [y.x.to_bits(), y.y.to_bits(), y.z.to_bits()]
                )
            };
            same(p.cross(q), a.cross(&b));
            same(p.div(k), a / k);
            same(p.scale(k), a * k);
            same(p.add(q), a + b);
            same(p.sub(q), a - b);
        }
    }
}
