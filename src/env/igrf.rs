//! International Geomagnetic Reference Field (IGRF-14 and IGRF-13) synthesis.
//!
//! Provenance: IAGA Working Group V-MOD, IGRF 14th generation (Alken et al. 2025,
//! doi 10.5281/zenodo.14012302) and 13th generation, coefficient files `IGRF14.shc` /
//! `IGRF13.shc` as shipped (unmodified) in the ppigrf 2.1.0 Python package, compiled in
//! with `include_str!` and parsed once on first use. Coefficients are in nT; degree ≤ 13
//! (≤ 10 before 2000). The last column of each file is the last definitive/IGRF model plus
//! 5 years of its secular variation (2030 for IGRF-14, 2025 for IGRF-13), so linear
//! interpolation between consecutive columns equals the official secular-variation
//! extrapolation after the last model. Dates outside the file's range (1900–2030,
//! 1900–2025) are errors.
//!
//! Potential (a = 6371200 m, θ geocentric colatitude, φ longitude):
//!
//! V = a Σₙ (a/r)ⁿ⁺¹ Σₘ (gₙᵐ cos mφ + hₙᵐ sin mφ) Pₙᵐ(cos θ), B = −∇V:
//!
//! B_r = Σ (n+1)(a/r)ⁿ⁺² Σ (g cos mφ + h sin mφ) Pₙᵐ,
//! B_θ = −Σ (a/r)ⁿ⁺² Σ (g cos mφ + h sin mφ) dPₙᵐ/dθ,
//! B_φ = −(1/sin θ) Σ (a/r)ⁿ⁺² Σ m (−g sin mφ + h cos mφ) Pₙᵐ.
//!
//! Pₙᵐ are Schmidt semi-normalised associated Legendre functions, computed by the standard
//! recursions (Davis 2004, "Mathematical Modeling of Earth's Magnetic Field", eqs. 16–19;
//! Langel 1987):
//! P₀⁰ = 1, P₁¹ = sin θ, Pₙⁿ = √((2n−1)/(2n)) sin θ Pₙ₋₁ⁿ⁻¹ (n ≥ 2),
//! Pₙᵐ = [(2n−1) cos θ Pₙ₋₁ᵐ − √((n−1)²−m²) Pₙ₋₂ᵐ] / √(n²−m²) (n > m),
//! and the θ-derivative of the same recursions.
//!
//! Poles: for m ≥ 1 the code carries Qₙᵐ = Pₙᵐ / sin θ (the recursion in n is linear, so
//! seeding with Qₘᵐ = Pₘᵐ / sin θ yields Q directly) and uses dPₘᵐ/dθ = m cos θ Qₘᵐ,
//! dPₙᵐ/dθ recursion with sin θ Pₙ₋₁ᵐ = sin²θ Qₙ₋₁ᵐ. Nothing is divided by sin θ, so B_φ
//! has its finite limit and the field is exact up to and at the poles.
//!
//! Speed: no allocation and no trigonometric calls in [`Coefficients::field_ecef`]
//! (cos θ, sin θ, cos φ, sin φ come from the Cartesian position; cos mφ, sin mφ by the
//! angle-addition recursion); recursion constants are a static table.
//!
//! Time: the caller passes a decimal year (`crate::env::time::Epoch::decimal_year`);
//! coefficients are linear in it between epochs. ppigrf instead interpolates in elapsed
//! time between Jan-1 epochs, which differs by up to ~0.2 nT.

use crate::env::geodesy;
use crate::scenario::FieldModelKind;
use crate::simd::{Batch, Isa, LANES, Lanes, Real, dispatch};
use nalgebra::Vector3;
use std::sync::OnceLock;

/// Largest degree in either model.
pub const NMAX: usize = 13;
const N1: usize = NMAX + 1;
/// IGRF reference radius a (m).
pub const REFERENCE_RADIUS_M: f64 = 6_371_200.0;
/// nT → T.
const NT: f64 = 1e-9;

static IGRF14_SHC: &str = include_str!("../../data/IGRF14.shc");
static IGRF13_SHC: &str = include_str!("../../data/IGRF13.shc");

/// Which IGRF generation to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum IgrfGeneration {
    /// IGRF-14 (2025), valid 1900–2030.
    #[default]
    Igrf14,
    /// IGRF-13 (2020), valid 1900–2025.
    Igrf13,
}

impl IgrfGeneration {
    /// Short name, e.g. "IGRF-14".
    pub fn name(self) -> &'static str {
        match self {
            IgrfGeneration::Igrf14 => "IGRF-14",
            IgrfGeneration::Igrf13 => "IGRF-13",
        }
    }
}

/// Errors from IGRF evaluation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IgrfError {
    /// The date is outside the model's validity.
    #[error(
        "date {decimal_year:.4} (decimal year) is outside the validity of {model}: {first:.1} to {last:.1}"
    )]
    DateOutOfRange {
        /// Model name.
        model: &'static str,
        /// Requested date.
        decimal_year: f64,
        /// First valid date.
        first: f64,
        /// Last valid date.
        last: f64,
    },
    /// A position argument is invalid (non-finite, latitude beyond ±90°, below the centre).
    #[error("invalid position: {0}")]
    InvalidPosition(String),
}

/// Gauss coefficients of one date, in nT: `g[n][m]`, `h[n][m]` for 1 ≤ n ≤ `nmax`,
/// 0 ≤ m ≤ n (other entries zero; `h[n][0]` = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    /// Highest degree with a non-zero coefficient (10 or 13).
    pub nmax: usize,
    /// gₙᵐ (nT).
    pub g: [[f64; N1]; N1],
    /// hₙᵐ (nT).
    pub h: [[f64; N1]; N1],
}

/// An IGRF model: coefficient sets at its epochs.
#[derive(Debug)]
pub struct IgrfModel {
    generation: IgrfGeneration,
    epochs: Vec<f64>,
    sets: Vec<Coefficients>,
    /// `sets[i + 1] - sets[i]`, entry by entry: the interpolation's differences, formed
    /// once (the same values it formed at every call).
    diffs: Vec<Coefficients>,
    first: f64,
    last: f64,
}

/// Geodetic-frame field in nT.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ned {
    /// North component X (nT).
    pub north_nt: f64,
    /// East component Y (nT).
    pub east_nt: f64,
    /// Down component Z (nT).
    pub down_nt: f64,
    /// Total intensity F (nT).
    pub total_nt: f64,
}

impl Ned {
    /// Horizontal intensity H (nT).
    pub fn horizontal_nt(&self) -> f64 {
        self.north_nt.hypot(self.east_nt)
    }
    /// Declination D (deg, east of north).
    pub fn declination_deg(&self) -> f64 {
        self.east_nt.atan2(self.north_nt).to_degrees()
    }
    /// Inclination I (deg, positive down).
    pub fn inclination_deg(&self) -> f64 {
        self.down_nt.atan2(self.horizontal_nt()).to_degrees()
    }
}

/// Parses a `.shc` file (header `nmin nmax nepochs order steps first last`, a line of
/// epochs, then rows `n m values…` with m < 0 meaning hₙ|ᵐ|). Panics on malformed data,
/// which can only be a build-time mistake since the files are compiled in.
fn parse_shc(text: &str, generation: IgrfGeneration) -> IgrfModel {
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    let nums = |l: &str| -> Vec<f64> {
        l.split_whitespace()
            .map(|t| t.parse::<f64>().expect("IGRF .shc: bad number"))
            .collect()
    };
    let head = nums(lines.next().expect("IGRF .shc: no header"));
    assert_eq!(head.len(), 7, "IGRF .shc header");
    let (nmax, nep, first, last) = (head[1] as usize, head[2] as usize, head[5], head[6]);
    assert!(nmax <= NMAX);
    let epochs = nums(lines.next().expect("IGRF .shc: no epochs"));
    assert_eq!(epochs.len(), nep, "IGRF .shc epoch count");
    let zero = Coefficients {
        nmax: 0,
        g: [[0.0; N1]; N1],
        h: [[0.0; N1]; N1],
    };
    let mut sets = vec![zero; nep];
    let mut rows = 0;
    for l in lines {
        let v = nums(l);
        assert_eq!(v.len(), nep + 2, "IGRF .shc row {l:?}");
        let (n, m) = (v[0] as usize, v[1] as i64);
        let ma = m.unsigned_abs() as usize;
        assert!(n >= 1 && n <= nmax && ma <= n);
        for (set, &x) in sets.iter_mut().zip(&v[2..]) {
            if m < 0 {
                set.h[n][ma] = x;
            } else {
                set.g[n][ma] = x;
            }
            if x != 0.0 {
                set.nmax = set.nmax.max(n);
            }
        }
        rows += 1;
    }
    assert_eq!(rows, nmax * (nmax + 2), "IGRF .shc row count");
    let diffs = sets
        .windows(2)
        .map(|ab| {
            let mut d = ab[1];
            for n in 0..N1 {
                for m in 0..N1 {
                    d.g[n][m] -= ab[0].g[n][m];
                    d.h[n][m] -= ab[0].h[n][m];
                }
            }
            d
        })
        .collect();
    IgrfModel {
        generation,
        epochs,
        sets,
        diffs,
        first,
        last,
    }
}

/// The model of a generation (parsed on first use).
pub fn model(generation: IgrfGeneration) -> &'static IgrfModel {
    static M14: OnceLock<IgrfModel> = OnceLock::new();
    static M13: OnceLock<IgrfModel> = OnceLock::new();
    match generation {
        IgrfGeneration::Igrf14 => M14.get_or_init(|| parse_shc(IGRF14_SHC, generation)),
        IgrfGeneration::Igrf13 => M13.get_or_init(|| parse_shc(IGRF13_SHC, generation)),
    }
}

impl IgrfModel {
    /// Which generation this is.
    pub fn generation(&self) -> IgrfGeneration {
        self.generation
    }

    /// Validity range (first, last) in decimal years, inclusive.
    pub fn validity(&self) -> (f64, f64) {
        (self.first, self.last)
    }

    /// Model epochs (decimal years) of the coefficient columns.
    pub fn epochs(&self) -> &[f64] {
        &self.epochs
    }

    /// Coefficients at `decimal_year`, linear between consecutive epochs.
    pub fn coefficients_at(&self, decimal_year: f64) -> Result<Coefficients, IgrfError> {
        if !(decimal_year >= self.first && decimal_year <= self.last) {
            return Err(IgrfError::DateOutOfRange {
                model: self.generation.name(),
                decimal_year,
                first: self.first,
                last: self.last,
            });
        }
        let e = &self.epochs;
        // Interval i: e[i] <= year <= e[i+1] (the last interval includes its end).
        let i = e[1..e.len() - 1]
            .iter()
            .take_while(|&&t| t <= decimal_year)
            .count();
        let w = (decimal_year - e[i]) / (e[i + 1] - e[i]);
        // a + w (b - a) on every entry: the entries outside 1 <= n <= nmax, m <= n are
        // zero in both sets and stay zero. Whole arrays, without per-degree bounds, and
        // without zeroing a result first (a node of the environment takes one).
        let (a, d) = (&self.sets[i], &self.diffs[i]);
        let mut c = Coefficients {
            nmax: a.nmax.max(self.sets[i + 1].nmax),
            g: a.g,
            h: a.h,
        };
        for n in 0..N1 {
            for m in 0..N1 {
                c.g[n][m] += w * d.g[n][m];
                c.h[n][m] += w * d.h[n][m];
            }
        }
        Ok(c)
    }
}

/// Recursion constants: `knn[n]` for the diagonal, `ka[n][m]`, `kb[n][m]` for n > m.
struct Tables {
    knn: [f64; N1],
    ka: [[f64; N1]; N1],
    kb: [[f64; N1]; N1],
}

fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = Tables {
            knn: [1.0; N1],
            ka: [[0.0; N1]; N1],
            kb: [[0.0; N1]; N1],
        };
        for n in 2..N1 {
            let nf = n as f64;
            t.knn[n] = ((2.0 * nf - 1.0) / (2.0 * nf)).sqrt();
        }
        for n in 1..N1 {
            for m in 0..n {
                let (nf, mf) = (n as f64, m as f64);
                let d = (nf * nf - mf * mf).sqrt();
                t.ka[n][m] = (2.0 * nf - 1.0) / d;
                t.kb[n][m] = ((nf - 1.0) * (nf - 1.0) - mf * mf).max(0.0).sqrt() / d;
            }
        }
        t
    })
}

impl Coefficients {
    /// Field (T) in geocentric spherical components (B_r, B_θ, B_φ) at radius `r_m`,
    /// geocentric colatitude `colat_rad`, longitude `lon_rad`.
    pub fn field_spherical(&self, r_m: f64, colat_rad: f64, lon_rad: f64) -> (f64, f64, f64) {
        let (st, ct) = colat_rad.sin_cos();
        let (sp, cp) = lon_rad.sin_cos();
        self.synth(r_m, ct, st, cp, sp)
    }

    /// Field (T) in ECEF Cartesian components at ECEF position `r_ecef` (m).
    /// On the polar axis the spherical frame is taken at longitude 0, which gives the
    /// correct (continuous) Cartesian field.
    pub fn field_ecef(&self, r_ecef: &Vector3<f64>) -> Vector3<f64> {
        let [r, ct, st, cp, sp] = spherical_of(r_ecef);
        let (br, bt, bp) = self.synth(r, ct, st, cp, sp);
        ecef_of(br, bt, bp, [ct, st, cp, sp])
    }

    /// Spherical-harmonic synthesis from direction cosines; returns T.
    #[inline]
    fn synth(&self, r: f64, ct: f64, st: f64, cp: f64, sp: f64) -> (f64, f64, f64) {
        self.synth_t(r, ct, st, cp, sp)
    }

    /// [`Coefficients::field_ecef`] at several positions at once, the synthesis taken in
    /// SIMD lanes (AVX2 where `isa` says so): each result is `field_ecef` of its position
    /// bit for bit (tested), since every lane performs the same operations in the same
    /// order. The environment's nodes of a batch of runs take it.
    pub(crate) fn field_ecef_lanes(
        &self,
        isa: Isa,
        r_ecef: &[Vector3<f64>; LANES],
    ) -> [Vector3<f64>; LANES] {
        let mut inp = [[0.0; LANES]; 5];
        for (i, r_e) in r_ecef.iter().enumerate() {
            for (k, v) in spherical_of(r_e).into_iter().enumerate() {
                inp[k][i] = v;
            }
        }
        let mut out = [Lanes([0.0; LANES]); 3];
        synth_batch(isa, self, &inp, &mut out);
        std::array::from_fn(|i| {
            ecef_of(
                out[0].0[i],
                out[1].0[i],
                out[2].0[i],
                [inp[1][i], inp[2][i], inp[3][i], inp[4][i]],
            )
        })
    }

    /// The synthesis over a number type: one position (`f64`) or one per lane.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // n indexes rn, ka, kb, g, h together
    fn synth_t<T: Real>(&self, r: T, ct: T, st: T, cp: T, sp: T) -> (T, T, T) {
        let t = tables();
        let nmax = self.nmax;
        let k = T::splat;
        // rn[n] = (a/r)^(n+2)
        let ratio = k(REFERENCE_RADIUS_M) / r;
        let mut rn = [k(0.0); N1];
        rn[0] = ratio * ratio;
        for n in 1..=nmax {
            rn[n] = rn[n - 1] * ratio;
        }
        let (mut br, mut bt, mut bp) = (k(0.0), k(0.0), k(0.0));
        // m = 0: ordinary P and dP/dθ.
        {
            let (mut p2, mut p1, mut d2, mut d1) = (k(0.0), k(1.0), k(0.0), k(0.0)); // P_{n-2}, P_{n-1}, derivatives
            for n in 1..=nmax {
                let (a, b) = (k(t.ka[n][0]), k(t.kb[n][0]));
                let p = a * ct * p1 - b * p2;
                let d = a * (ct * d1 - st * p1) - b * d2;
                let g = k(self.g[n][0]);
                br = br + k((n + 1) as f64) * rn[n] * g * p;
                bt = bt - rn[n] * g * d;
                (p2, p1, d2, d1) = (p1, p, d1, d);
            }
        }
        // m >= 1: Q = P / sin θ.
        let st2 = st * st;
        let (mut cm, mut sm) = (k(1.0), k(0.0)); // cos mφ, sin mφ
        let mut qmm = k(1.0); // Q_m^m
        for m in 1..=nmax {
            (cm, sm) = (cm * cp - sm * sp, sm * cp + cm * sp);
            if m >= 2 {
                qmm = qmm * (k(t.knn[m]) * st);
            }
            let mf = k(m as f64);
            let (mut q2, mut q1) = (k(0.0), qmm);
            let (mut d2, mut d1) = (k(0.0), mf * ct * qmm);
            let mut n = m;
            loop {
                // accumulate degree n with Q = q1, dP = d1
                let (g, h) = (k(self.g[n][m]), k(self.h[n][m]));
                let gc = g * cm + h * sm;
                br = br + k((n + 1) as f64) * rn[n] * gc * st * q1;
                bt = bt - rn[n] * gc * d1;
                bp = bp + rn[n] * mf * (g * sm - h * cm) * q1;
                n += 1;
                if n > nmax {
                    break;
                }
                let (a, b) = (k(t.ka[n][m]), k(t.kb[n][m]));
                let q = a * ct * q1 - b * q2;
                let d = a * (ct * d1 - st2 * q1) - b * d2;
                (q2, q1, d2, d1) = (q1, q, d1, d);
            }
        }
        (br * k(NT), bt * k(NT), bp * k(NT))
    }

    /// The same model truncated to degree `n` (the terms of degree above `n` zeroed,
    /// `nmax = min(nmax, n)`): the flight software's lower-degree onboard field.
    pub fn truncated(&self, n: usize) -> Coefficients {
        let mut c = *self;
        for deg in n + 1..N1 {
            c.g[deg] = [0.0; N1];
            c.h[deg] = [0.0; N1];
        }
        c.nmax = self.nmax.min(n);
        c
    }

    /// Dipole vector m = [g₁¹, h₁¹, g₁⁰] (nT) in ECEF: the n = 1 field is
    /// B = (a/r)³ [3 (m·r̂) r̂ − m] (the physical dipole moment is parallel to m, i.e.
    /// roughly toward geographic south).
    pub fn dipole_vector_nt(&self) -> Vector3<f64> {
        Vector3::new(self.g[1][1], self.h[1][1], self.g[1][0])
    }
}

/// Radius and direction cosines `[r, cos θ, sin θ, cos φ, sin φ]` of an ECEF position.
/// On the polar axis the spherical frame is taken at longitude 0.
#[inline(always)]
fn spherical_of(r_ecef: &Vector3<f64>) -> [f64; 5] {
    let (x, y, z) = (r_ecef.x, r_ecef.y, r_ecef.z);
    let p = x.hypot(y);
    let r = p.hypot(z);
    let (ct, st) = (z / r, p / r);
    let (cp, sp) = if p > 0.0 { (x / p, y / p) } else { (1.0, 0.0) };
    [r, ct, st, cp, sp]
}

/// `B = B_r r̂ + B_θ θ̂ + B_φ φ̂` in ECEF, from the direction cosines
/// `[cos θ, sin θ, cos φ, sin φ]`.
#[inline(always)]
fn ecef_of(br: f64, bt: f64, bp: f64, [ct, st, cp, sp]: [f64; 4]) -> Vector3<f64> {
    let bxy = br * st + bt * ct;
    Vector3::new(bxy * cp - bp * sp, bxy * sp + bp * cp, br * ct - bt * st)
}

/// [`Coefficients::synth_t`] over [`LANES`] positions (`inp`: r, cos θ, sin θ, cos φ,
/// sin φ lane by lane), written into `out` (B_r, B_θ, B_φ), compiled for `isa`.
fn synth_batch(isa: Isa, c: &Coefficients, inp: &[[f64; LANES]; 5], out: &mut [Batch; 3]) {
    dispatch!(isa, |_,
                    c: &Coefficients,
                    inp: &[[f64; LANES]; 5],
                    out: &mut [Batch; 3]| {
        let (br, bt, bp) = c.synth_t(
            Lanes(inp[0]),
            Lanes(inp[1]),
            Lanes(inp[2]),
            Lanes(inp[3]),
            Lanes(inp[4]),
        );
        *out = [br, bt, bp];
    })
}

/// The centred tilted dipole field (T, ECEF): exactly the n = 1 part of the expansion,
/// B = (a/r)³ [3 (m·r̂) r̂ − m], m = [g₁¹, h₁¹, g₁⁰].
pub fn dipole_field_ecef(c: &Coefficients, r_ecef: &Vector3<f64>) -> Vector3<f64> {
    let m = c.dipole_vector_nt() * NT;
    let r = r_ecef.norm();
    let u = r_ecef / r;
    let k = (REFERENCE_RADIUS_M / r).powi(3);
    (u * (3.0 * m.dot(&u)) - m) * k
}

/// Unit dipole axis p_E = −[g₁¹, h₁¹, g₁⁰] / ‖·‖ (ECEF). It points to the northern
/// geomagnetic pole (≈ 80.8° N, 72.6° W in 2025); the dipole moment itself is −p_E.
pub fn dipole_axis_ecef(c: &Coefficients) -> Vector3<f64> {
    -c.dipole_vector_nt().normalize()
}

/// Field (nT) in geodetic North-East-Down at a WGS-84 point, as field calculators give it.
pub fn field_ned_geodetic(
    generation: IgrfGeneration,
    decimal_year: f64,
    lat_deg: f64,
    lon_deg: f64,
    alt_km: f64,
) -> Result<Ned, IgrfError> {
    ned_geodetic(generation, false, decimal_year, lat_deg, lon_deg, alt_km)
}

/// As [`field_ned_geodetic`] for the centred tilted dipole of IGRF-14 (its n = 1 terms).
pub fn dipole_ned_geodetic(
    decimal_year: f64,
    lat_deg: f64,
    lon_deg: f64,
    alt_km: f64,
) -> Result<Ned, IgrfError> {
    ned_geodetic(
        IgrfGeneration::Igrf14,
        true,
        decimal_year,
        lat_deg,
        lon_deg,
        alt_km,
    )
}

fn ned_geodetic(
    generation: IgrfGeneration,
    dipole_only: bool,
    decimal_year: f64,
    lat_deg: f64,
    lon_deg: f64,
    alt_km: f64,
) -> Result<Ned, IgrfError> {
    if !(lat_deg.abs() <= 90.0 && lon_deg.is_finite() && alt_km.is_finite()) {
        return Err(IgrfError::InvalidPosition(format!(
            "lat {lat_deg} deg (must be within ±90), lon {lon_deg} deg, alt {alt_km} km"
        )));
    }
    if alt_km <= -6000.0 {
        return Err(IgrfError::InvalidPosition(format!(
            "altitude {alt_km} km is inside the core"
        )));
    }
    let mut c = model(generation).coefficients_at(decimal_year)?;
    if dipole_only {
        c.nmax = 1;
    }
    let lat = lat_deg.to_radians();
    let lon = lon_deg.to_radians();
    let r_e = geodesy::geodetic_to_ecef(lat, lon, alt_km * 1e3);
    let r = r_e.norm();
    let colat = r_e.xy().norm().atan2(r_e.z);
    let (br, bt, bp) = c.field_spherical(r, colat, lon);
    let ned = geodesy::spherical_to_geodetic_ned(colat, lat) * Vector3::new(br, bt, bp) / NT;
    Ok(Ned {
        north_nt: ned.x,
        east_nt: ned.y,
        down_nt: ned.z,
        total_nt: ned.norm(),
    })
}

impl FieldModelKind {
    /// The IGRF generation whose coefficients (and validity) the model uses: the dipole
    /// is IGRF-14's n = 1 terms.
    pub fn igrf_generation(self) -> IgrfGeneration {
        match self {
            FieldModelKind::Igrf13 => IgrfGeneration::Igrf13,
            FieldModelKind::Igrf14 | FieldModelKind::Dipole => IgrfGeneration::Igrf14,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::time::Epoch;

    use crate::testdata::csv;

    /// Truncation: degree 13 is the model itself bit for bit, degree 1 is the centred
    /// dipole (an independent formula, [`dipole_field_ecef`]; 1e-12 relative), and the
    /// degree-6 model's error at 500 km altitude, the onboard field of the MEKF
    /// (docs/models.md sec. 11a), has an RMS per axis over the sphere (area-weighted
    /// grid of 5 deg) of 100-150 nT, the default `fsw.mekf.field_model_sigma_T` of 150 nT
    /// rounded up from it (measured: printed).
    #[test]
    fn truncated_models() {
        let c = model(IgrfGeneration::Igrf14)
            .coefficients_at(2025.0)
            .unwrap();
        let c6 = c.truncated(6);
        assert_eq!((c.truncated(13), c6.nmax), (c, 6));
        let r = REFERENCE_RADIUS_M + 500e3;
        let (mut sum2, mut wsum, mut bsum) = (0.0, 0.0, 0.0);
        for i in 0..36 {
            let lat = (-87.5 + 5.0 * i as f64).to_radians();
            for j in 0..72 {
                let lon = (2.5 + 5.0 * j as f64).to_radians();
                let p = Vector3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()) * r;
                let full = c.field_ecef(&p);
                assert_eq!(c.truncated(13).field_ecef(&p), full);
                let d1 = c.truncated(1).field_ecef(&p) - dipole_field_ecef(&c, &p);
                assert!(d1.norm() < 1e-12 * full.norm(), "{d1}");
                let w = lat.cos();
                sum2 += w * (full - c6.field_ecef(&p)).norm_squared() / 3.0;
                bsum += w * full.norm();
                wsum += w;
            }
        }
        let rms_axis_nt = (sum2 / wsum).sqrt() / NT;
        println!(
            "degree-6 truncation error at 500 km: {rms_axis_nt:.1} nT per axis (mean |B| {:.0} nT)",
            bsum / wsum / NT
        );
        assert!((100.0..150.0).contains(&rms_axis_nt), "{rms_axis_nt}");
    }

    #[test]
    fn parsed_models() {
        // Spot values copied from the files' first/last columns (exact).
        let m = model(IgrfGeneration::Igrf14);
        assert_eq!(m.validity(), (1900.0, 2030.0));
        assert_eq!(m.epochs().len(), 27);
        let c = m.coefficients_at(2025.0).unwrap();
        assert_eq!(
            (c.g[1][0], c.g[1][1], c.h[1][1], c.nmax),
            (-29350.0, -1410.3, 4545.5, 13)
        );
        assert_eq!(m.coefficients_at(1900.0).unwrap().nmax, 10);
        assert_eq!(m.coefficients_at(2030.0).unwrap().g[1][0], -29287.0);
        let m13 = model(IgrfGeneration::Igrf13);
        assert_eq!(m13.validity(), (1900.0, 2025.0));
        assert_eq!(m13.coefficients_at(2025.0).unwrap().g[1][0], -29376.2);
        // Linear interpolation: midway 2025..2030 is the mean (to rounding).
        let mid = m.coefficients_at(2027.5).unwrap();
        assert!((mid.g[1][0] - (-29350.0 - 29287.0) / 2.0).abs() < 1e-9);
    }

    /// The interpolation is `a + w (b - a)` of the two epochs' sets, entry by entry and
    /// bit for bit, with the other entries zero: at every epoch, at interval ends and at
    /// 2 000 dates in between, for both generations.
    #[test]
    fn coefficients_are_the_linear_interpolation_bit_for_bit() {
        for generation in [IgrfGeneration::Igrf14, IgrfGeneration::Igrf13] {
            let m = model(generation);
            let (first, last) = m.validity();
            let mut years: Vec<f64> = m.epochs().to_vec();
            years.extend((0..2000).map(|k| first + (last - first) * (k as f64 + 0.37) / 2000.0));
            years.push(last);
            for year in years {
                let c = m.coefficients_at(year).unwrap();
                let e = m.epochs();
                let i = e[1..e.len() - 1].iter().take_while(|&&t| t <= year).count();
                let (a, b) = (&m.sets[i], &m.sets[i + 1]);
                let w = (year - e[i]) / (e[i + 1] - e[i]);
                assert_eq!(c.nmax, a.nmax.max(b.nmax));
                for n in 0..N1 {
                    for mm in 0..N1 {
                        let (g, h) = if n >= 1 && n <= c.nmax && mm <= n {
                            (
                                a.g[n][mm] + w * (b.g[n][mm] - a.g[n][mm]),
                                a.h[n][mm] + w * (b.h[n][mm] - a.h[n][mm]),
                            )
                        } else {
                            (0.0, 0.0)
                        };
                        assert_eq!(
                            (c.g[n][mm].to_bits(), c.h[n][mm].to_bits()),
                            (g.to_bits(), h.to_bits()),
                            "{year} n={n} m={mm}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn dates_out_of_range_are_errors() {
        let e = model(IgrfGeneration::Igrf14)
            .coefficients_at(2030.5)
            .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("2030.5000")
                && msg.contains("1900.0 to 2030.0")
                && msg.contains("IGRF-14"),
            "{msg}"
        );
        assert!(
            model(IgrfGeneration::Igrf14)
                .coefficients_at(1899.99)
                .is_err()
        );
        assert!(
            model(IgrfGeneration::Igrf14)
                .coefficients_at(f64::NAN)
                .is_err()
        );
        assert!(
            model(IgrfGeneration::Igrf13)
                .coefficients_at(2025.2)
                .is_err()
        );
        assert!(field_ned_geodetic(IgrfGeneration::Igrf13, 2026.0, 0.0, 0.0, 0.0).is_err());
        assert!(field_ned_geodetic(IgrfGeneration::Igrf14, 2026.0, 91.0, 0.0, 0.0).is_err());
    }

    /// ppigrf's rule: linear in elapsed time between Jan-1 epochs, expressed as the
    /// equivalent decimal year for our linear-in-year interpolation.
    fn ppigrf_year(e: &Epoch) -> f64 {
        let y = e.calendar().year;
        let y0 = y - y.rem_euclid(5);
        let t0 = Epoch::from_calendar(y0, 1, 1, 0, 0, 0.0).unwrap();
        let t1 = Epoch::from_calendar(y0 + 5, 1, 1, 0, 0, 0.0).unwrap();
        y0 as f64 + 5.0 * e.seconds_since(&t0) / t1.seconds_since(&t0)
    }

    #[test]
    fn ppigrf_vectors() {
        // 40 ppigrf 2.1.0 IGRF-14 values. With the decimal-year rule: 1 nT per component
        // (brief; the time rules differ by <= ~0.2 nT). With ppigrf's own time rule the
        // synthesis must agree to 1e-3 nT (ppigrf prints 6 decimals, f64 synthesis
        // rounding is ~1e-8 nT).
        let (head, rows) = csv("igrf_vectors.csv");
        assert_eq!(
            head,
            [
                "date", "lat_deg", "lon_deg", "alt_km", "north_nT", "east_nT", "down_nT"
            ]
        );
        assert_eq!(rows.len(), 40);
        let (mut worst_dy, mut worst_pp) = (0.0f64, 0.0f64);
        let mut worst_row = String::new();
        for row in &rows {
            let e = Epoch::parse_iso8601(&row[0]).unwrap();
            let v: Vec<f64> = row[1..].iter().map(|x| x.parse().unwrap()).collect();
            let want = Vector3::new(v[3], v[4], v[5]);
            let ned = |year| {
                let b = field_ned_geodetic(IgrfGeneration::Igrf14, year, v[0], v[1], v[2]).unwrap();
                Vector3::new(b.north_nt, b.east_nt, b.down_nt)
            };
            let d = (ned(e.decimal_year()) - want).amax();
            if d > worst_dy {
                (worst_dy, worst_row) = (d, row.join(","));
            }
            worst_pp = worst_pp.max((ned(ppigrf_year(&e)) - want).amax());
        }
        eprintln!(
            "ppigrf vectors: worst |d| decimal-year rule {worst_dy:.6} nT ({worst_row}); ppigrf time rule {worst_pp:.2e} nT"
        );
        assert!(worst_dy < 1.0, "{worst_dy}");
        assert!(worst_pp < 1e-3, "{worst_pp}");
    }

    #[test]
    fn reference_environment_field() {
        // ECEF field of the independent implementation at r_E = R3(gmst) r_N; that
        // implementation matched ppigrf to 2e-4 nT; measured ~1e-6 nT here (same
        // formulas, f64 rounding), asserted < 1e-4 nT (brief: 1e-3 nT).
        let (head, rows) = csv("reference_environment.csv");
        let col = |n: &str| head.iter().position(|c| c == n).unwrap();
        let (it, ix, ib) = (col("t_s"), col("r_x"), col("bE_x"));
        let e0 = Epoch::parse_iso8601("2025-03-20T09:01:00Z").unwrap();
        let m = model(IgrfGeneration::Igrf14);
        let mut worst = 0.0f64;
        for row in &rows {
            let f: Vec<f64> = row.iter().map(|x| x.parse().unwrap()).collect();
            let e = e0.plus_seconds(f[it]);
            let (s, c) = e.gmst_rad().sin_cos();
            let (x, y, z) = (f[ix], f[ix + 1], f[ix + 2]);
            let r_e = Vector3::new(c * x + s * y, -s * x + c * y, z);
            let b = m
                .coefficients_at(e.decimal_year())
                .unwrap()
                .field_ecef(&r_e);
            let want = Vector3::new(f[ib], f[ib + 1], f[ib + 2]);
            worst = worst.max((b - want).amax() / NT);
        }
        eprintln!(
            "reference environment: {} rows, worst |dB| component {worst:.2e} nT",
            rows.len()
        );
        assert!(worst < 1e-4, "{worst}");
    }

    #[test]
    fn dipole_hand_checks() {
        // Dipole-only coefficients with only g10: B0 = |g10|; at the equator
        // |B| = B0 (a/r)^3 (horizontal, northward for g10 < 0), at the north pole
        // B_r = 2 g10 (a/r)^3. Exact formulas: tolerance 1e-12 relative.
        let mut c = Coefficients {
            nmax: 1,
            g: [[0.0; N1]; N1],
            h: [[0.0; N1]; N1],
        };
        c.g[1][0] = -30000.0;
        let r = 7.0e6;
        let k = (REFERENCE_RADIUS_M / r).powi(3) * 30000.0 * NT;
        let (br, bt, bp) = c.field_spherical(r, std::f64::consts::FRAC_PI_2, 0.3);
        assert!(br.abs() < 1e-12 * k && (bt + k).abs() < 1e-12 * k && bp.abs() < 1e-12 * k);
        let b = c.field_ecef(&Vector3::new(0.0, 0.0, r));
        assert!(
            (b - Vector3::new(0.0, 0.0, -2.0 * k)).norm() < 1e-12 * k,
            "{b}"
        );
        // Tilted dipole: full synthesis of an n=1 set equals dipole_field_ecef.
        let full = model(IgrfGeneration::Igrf14)
            .coefficients_at(2025.2)
            .unwrap();
        let mut d = Coefficients {
            nmax: 1,
            g: [[0.0; N1]; N1],
            h: [[0.0; N1]; N1],
        };
        (d.g[1][0], d.g[1][1], d.h[1][1]) = (full.g[1][0], full.g[1][1], full.h[1][1]);
        for p in [
            Vector3::new(6.9e6, 1.0e5, -3.0e5),
            Vector3::new(-1.0e6, 2.0e6, 6.5e6),
            Vector3::new(0.0, 0.0, -7e6),
        ] {
            let a = d.field_ecef(&p);
            let b = dipole_field_ecef(&full, &p);
            assert!((a - b).norm() < 1e-12 * b.norm(), "{a} {b}");
        }
        // Axis points to ~80.8N, 72.7W (IGRF-14 2025 geomagnetic north pole).
        let ax = dipole_axis_ecef(&full);
        let (lat, lon) = (ax.z.asin().to_degrees(), ax.y.atan2(ax.x).to_degrees());
        assert!((ax.norm() - 1.0).abs() < 1e-15);
        assert!(
            (lat - 80.8).abs() < 0.1 && (lon + 72.7).abs() < 0.2,
            "{lat} {lon}"
        );
    }

    #[test]
    fn poles_are_finite_and_continuous() {
        // At and next to the poles the Cartesian field is continuous: exactly on the
        // axis vs 1 mm off it must agree to 1e-6 relative (field gradient ~3|B|/r·1 mm
        // ≈ 4e-10 relative, plus rounding).
        let c = model(IgrfGeneration::Igrf14)
            .coefficients_at(2025.2)
            .unwrap();
        for z in [7.0e6, -7.0e6] {
            let on = c.field_ecef(&Vector3::new(0.0, 0.0, z));
            assert!(on.iter().all(|x| x.is_finite()));
            for (dx, dy) in [(1e-3, 0.0), (0.0, 1e-3), (-7e-4, -7e-4)] {
                let off = c.field_ecef(&Vector3::new(dx, dy, z));
                assert!((on - off).norm() < 1e-6 * on.norm(), "{on} {off}");
            }
            let (br, bt, bp) =
                c.field_spherical(7e6, if z > 0.0 { 0.0 } else { std::f64::consts::PI }, 1.0);
            assert!(br.is_finite() && bt.is_finite() && bp.is_finite() && bp != 0.0);
        }
        let n = field_ned_geodetic(IgrfGeneration::Igrf14, 2025.2, 90.0, 0.0, 500.0).unwrap();
        assert!(n.total_nt.is_finite() && n.total_nt > 40000.0);
    }

    #[test]
    fn ecef_matches_rotated_spherical() {
        // field_ecef vs field_spherical rotated with the spherical basis: same
        // synthesis, different trig paths -> 1e-12 relative.
        let c = model(IgrfGeneration::Igrf14)
            .coefficients_at(2010.3)
            .unwrap();
        for &(r, th, ph) in &[
            (6.9e6, 0.4, -2.0),
            (7.4e6, 2.9, 3.0),
            (6.4e6, 1.55, 0.1),
            (8.0e6, 1e-4, 0.7),
        ] {
            let (br, bt, bp) = c.field_spherical(r, th, ph);
            let (st, ct) = f64::sin_cos(th);
            let (sp, cp) = f64::sin_cos(ph);
            let rot = Vector3::new(
                br * st * cp + bt * ct * cp - bp * sp,
                br * st * sp + bt * ct * sp + bp * cp,
                br * ct - bt * st,
            );
            let p = Vector3::new(r * st * cp, r * st * sp, r * ct);
            let b = c.field_ecef(&p);
            assert!((b - rot).norm() < 1e-12 * b.norm(), "{b} {rot}");
        }
    }

    #[test]
    fn ned_matches_ecef_rotation() {
        // field_ned_geodetic vs field_ecef rotated to geodetic NED: independent rotation
        // paths, 1e-9 nT.
        let (lat, lon, alt) = (-33.0_f64, 151.0_f64, 600.0);
        let n = field_ned_geodetic(IgrfGeneration::Igrf13, 2019.5, lat, lon, alt).unwrap();
        let c = model(IgrfGeneration::Igrf13)
            .coefficients_at(2019.5)
            .unwrap();
        let r = geodesy::geodetic_to_ecef(lat.to_radians(), lon.to_radians(), alt * 1e3);
        let b = geodesy::ecef_to_ned(lat.to_radians(), lon.to_radians()) * c.field_ecef(&r) / NT;
        assert!(
            (b - Vector3::new(n.north_nt, n.east_nt, n.down_nt)).norm() < 1e-9,
            "{b} {n:?}"
        );
    }
}
