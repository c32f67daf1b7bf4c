//! UTC epochs, Julian dates, decimal years and Greenwich mean sidereal time.
//!
//! Time scales: UT1 = TT = UTC. Leap seconds and ΔT = TT - UT1 are ignored (|UT1 - UTC| < 0.9 s,
//! i.e. < 4e-6 rad of GMST; TT - UTC ≈ 69 s only matters for ephemerides, which the
//! simulator models at a much coarser level). Seconds 60 (leap seconds) are rejected.
//!
//! Representation: integer seconds since 2000-01-01T00:00:00 UTC plus a fraction in [0, 1),
//! so adding simulation seconds keeps sub-nanosecond precision for any realistic date.
//!
//! Calendar <-> day count: proleptic Gregorian, H. Hinnant's `days_from_civil` /
//! `civil_from_days` algorithms (exact integer arithmetic).
//!
//! Julian date: JD = 2451544.5 + (seconds since 2000-01-01T00:00Z) / 86400, so
//! J2000.0 = 2000-01-01T12:00Z = JD 2451545.0.
//!
//! GMST: IAU-1982 (Vallado, *Fundamentals of Astrodynamics and Applications*, eq. 3-47):
//!
//! GMST_s = 67310.54841 + (876600·3600 + 8640184.812866)·T + 0.093104·T² − 6.2e-6·T³,
//! T = (JD_UT1 − 2451545.0) / 36525,
//!
//! reduced modulo 86400 s and converted to radians in [0, 2π). Because
//! 876600·3600·T = 86400·d (d = days since J2000.0), that term modulo 86400 s is just the
//! seconds elapsed since the last 12:00 UTC, which we take exactly from the integer
//! representation instead of multiplying a large T (which would lose ~1e-7 rad).
//!
//! Decimal year: Y + (seconds since Y-01-01T00:00Z) / (seconds in year Y), 365 or 366 days.

use std::fmt;

/// Seconds per day.
const DAY_S: i64 = 86_400;
/// Days from 1970-01-01 to 2000-01-01 (the representation's origin).
const DAYS_1970_TO_2000: i64 = 10_957;

/// Errors from parsing or constructing an [`Epoch`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimeError {
    /// The text is not of the accepted ISO 8601 forms.
    #[error(
        "invalid UTC time {input:?}: {reason} (expected YYYY-MM-DD or YYYY-MM-DDTHH:MM:SS[.fff][Z|+00:00])"
    )]
    Format {
        /// The text given.
        input: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A calendar field is outside its range.
    #[error("invalid UTC time {input:?}: {field} = {value} is outside {min}..={max}")]
    OutOfRange {
        /// The text given (or a rendering of the numeric fields).
        input: String,
        /// Which field.
        field: &'static str,
        /// Its value.
        value: i64,
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
}

/// Broken-down UTC calendar time of an [`Epoch`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calendar {
    /// Year (proleptic Gregorian).
    pub year: i64,
    /// Month 1..=12.
    pub month: u32,
    /// Day of month 1..=31.
    pub day: u32,
    /// Hour 0..=23.
    pub hour: u32,
    /// Minute 0..=59.
    pub minute: u32,
    /// Seconds in [0, 60).
    pub second: f64,
}

/// A UTC instant (also used as UT1 and TT, see the module doc).
///
/// Stored as integer seconds since 2000-01-01T00:00:00 UTC plus a fraction in [0, 1).
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct Epoch {
    sec: i64,
    frac: f64,
}

/// Days since 1970-01-01 of a proleptic Gregorian date (Hinnant).
fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = i64::from((m + 9) % 12);
    let doy = (153 * mp + 2) / 5 + i64::from(d) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Proleptic Gregorian date of a day count since 1970-01-01 (Hinnant).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// True for Gregorian leap years.
fn is_leap(y: i64) -> bool {
    (y % 4 == 0 && y % 100 != 0) || y % 400 == 0
}

/// Number of days in month `m` of year `y`.
fn days_in_month(y: i64, m: u32) -> u32 {
    match m {
        2 if is_leap(y) => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

impl Epoch {
    /// J2000.0 = 2000-01-01T12:00:00 UTC (JD 2451545.0).
    pub const J2000: Epoch = Epoch {
        sec: 43_200,
        frac: 0.0,
    };

    /// Builds an epoch from UTC calendar fields; `second` in [0, 60).
    /// `input` is only used to quote in error messages.
    fn from_fields(
        input: &str,
        year: i64,
        month: u32,
        day: u32,
        hour: u32,
        minute: u32,
        second: f64,
    ) -> Result<Epoch, TimeError> {
        let range = |field, value: i64, min, max| {
            if value < min || value > max {
                Err(TimeError::OutOfRange {
                    input: input.to_string(),
                    field,
                    value,
                    min,
                    max,
                })
            } else {
                Ok(())
            }
        };
        range("year", year, 1, 9999)?;
        range("month", i64::from(month), 1, 12)?;
        range(
            "day",
            i64::from(day),
            1,
            i64::from(days_in_month(year, month)),
        )?;
        range("hour", i64::from(hour), 0, 23)?;
        range("minute", i64::from(minute), 0, 59)?;
        if !(second.is_finite() && (0.0..60.0).contains(&second)) {
            return Err(TimeError::Format {
                input: input.to_string(),
                reason: format!(
                    "second {second} is outside [0, 60) (leap seconds are not supported)"
                ),
            });
        }
        let whole = second.floor();
        let days = days_from_civil(year, month, day) - DAYS_1970_TO_2000;
        let sec = days * DAY_S + i64::from(hour) * 3600 + i64::from(minute) * 60 + whole as i64;
        Ok(Epoch {
            sec,
            frac: second - whole,
        })
    }

    /// Builds an epoch from UTC calendar fields (`second` in [0, 60)), validating each field.
    pub fn from_calendar(
        year: i64,
        month: u32,
        day: u32,
        hour: u32,
        minute: u32,
        second: f64,
    ) -> Result<Epoch, TimeError> {
        let text = format!("{year:04}-{month:02}-{day:02}T{hour:02}:{minute:02}:{second}Z");
        Self::from_fields(&text, year, month, day, hour, minute, second)
    }

    /// Parses `YYYY-MM-DDTHH:MM:SS[.fff][Z|±HH:MM]` (no suffix = UTC) or `YYYY-MM-DD`
    /// (midnight UTC). A non-zero offset such as `+02:00` is converted to UTC.
    /// `t`/`z` in lower case and a space instead of `T` are also accepted.
    pub fn parse_iso8601(text: &str) -> Result<Epoch, TimeError> {
        let s = text.trim();
        let fmt_err = |reason: &str| TimeError::Format {
            input: text.to_string(),
            reason: reason.to_string(),
        };
        let b = s.as_bytes();
        // Fixed-width digit field at byte offset `at`.
        let digits = |at: usize, len: usize, what: &str| -> Result<i64, TimeError> {
            let f = b
                .get(at..at + len)
                .ok_or_else(|| fmt_err(&format!("{what} is missing")))?;
            if !f.iter().all(u8::is_ascii_digit) {
                return Err(fmt_err(&format!("{what} must be {len} digits")));
            }
            Ok(f.iter()
                .fold(0i64, |acc, &c| acc * 10 + i64::from(c - b'0')))
        };
        let expect = |at: usize, c: u8| -> Result<(), TimeError> {
            if b.get(at) == Some(&c) {
                Ok(())
            } else {
                Err(fmt_err(&format!(
                    "expected '{}' at position {}",
                    c as char,
                    at + 1
                )))
            }
        };
        let year = digits(0, 4, "year")?;
        expect(4, b'-')?;
        let month = digits(5, 2, "month")?;
        expect(7, b'-')?;
        let day = digits(8, 2, "day")?;
        if b.len() == 10 {
            return Self::from_fields(text, year, month as u32, day as u32, 0, 0, 0.0);
        }
        if !matches!(b.get(10), Some(b'T' | b't' | b' ')) {
            return Err(fmt_err("expected 'T' after the date"));
        }
        let hour = digits(11, 2, "hour")?;
        expect(13, b':')?;
        let minute = digits(14, 2, "minute")?;
        expect(16, b':')?;
        let whole_s = digits(17, 2, "second")?;
        let mut i = 19;
        let mut frac_s = 0.0;
        if b.get(i) == Some(&b'.') {
            let start = i;
            i += 1;
            while b.get(i).is_some_and(u8::is_ascii_digit) {
                i += 1;
            }
            if i == start + 1 {
                return Err(fmt_err("expected digits after '.'"));
            }
            // "0.fff" parses exactly as a decimal fraction.
            frac_s = format!("0{}", &s[start..i])
                .parse::<f64>()
                .map_err(|_| fmt_err("bad fraction"))?;
        }
        let offset_s: i64 = match &s[i..] {
            "" | "Z" | "z" => 0,
            rest if (rest.starts_with('+') || rest.starts_with('-')) && rest.len() == 6 => {
                let sign = if rest.starts_with('-') { -1 } else { 1 };
                let oh = digits(i + 1, 2, "offset hours")?;
                expect(i + 3, b':')?;
                let om = digits(i + 4, 2, "offset minutes")?;
                if oh > 23 || om > 59 {
                    return Err(fmt_err("UTC offset out of range"));
                }
                sign * (oh * 3600 + om * 60)
            }
            _ => {
                return Err(fmt_err(
                    "unexpected text after the seconds (allowed: Z or ±HH:MM)",
                ));
            }
        };
        if whole_s > 59 {
            return Err(TimeError::OutOfRange {
                input: text.to_string(),
                field: "second (leap seconds unsupported)",
                value: whole_s,
                min: 0,
                max: 59,
            });
        }
        let e = Self::from_fields(
            text,
            year,
            month as u32,
            day as u32,
            hour as u32,
            minute as u32,
            whole_s as f64 + frac_s,
        )?;
        Ok(Epoch {
            sec: e.sec - offset_s,
            frac: e.frac,
        })
    }

    /// The instant `s` seconds later (`s` may be negative; must be finite).
    pub fn plus_seconds(&self, s: f64) -> Epoch {
        debug_assert!(s.is_finite(), "plus_seconds({s})");
        let total = self.frac + s;
        let whole = total.floor();
        let mut sec = self.sec + whole as i64;
        let mut frac = total - whole;
        if frac >= 1.0 {
            // total slightly negative can round to frac == 1.0
            frac -= 1.0;
            sec += 1;
        }
        Epoch { sec, frac }
    }

    /// Seconds from `earlier` to `self` (positive if `self` is later).
    pub fn seconds_since(&self, earlier: &Epoch) -> f64 {
        (self.sec - earlier.sec) as f64 + (self.frac - earlier.frac)
    }

    /// Seconds since J2000.0 (2000-01-01T12:00:00 UTC).
    pub fn seconds_since_j2000(&self) -> f64 {
        self.seconds_since(&Epoch::J2000)
    }

    /// Julian date (UTC, = UT1 = TT here) as one f64 (resolution ~40 µs).
    pub fn julian_date(&self) -> f64 {
        let (day, frac) = self.julian_date_split();
        day + frac
    }

    /// Julian date split into (day part, fraction of day): the integer Julian date at the
    /// preceding 12:00 UTC and the fraction of a day since then in [0, 1).
    pub fn julian_date_split(&self) -> (f64, f64) {
        let s = self.sec - 43_200; // seconds since J2000.0
        let days = s.div_euclid(DAY_S);
        let sod = s.rem_euclid(DAY_S) as f64 + self.frac;
        (2_451_545.0 + days as f64, sod / DAY_S as f64)
    }

    /// Broken-down UTC calendar fields.
    pub fn calendar(&self) -> Calendar {
        let days = self.sec.div_euclid(DAY_S);
        let sod = self.sec.rem_euclid(DAY_S);
        let (year, month, day) = civil_from_days(days + DAYS_1970_TO_2000);
        Calendar {
            year,
            month,
            day,
            hour: (sod / 3600) as u32,
            minute: (sod % 3600 / 60) as u32,
            second: (sod % 60) as f64 + self.frac,
        }
    }

    /// ISO 8601 UTC text `YYYY-MM-DDTHH:MM:SS[.ffffff]Z`, rounded to the microsecond,
    /// trailing zeros of the fraction dropped (round-trips through [`Epoch::parse_iso8601`]).
    pub fn to_iso8601(&self) -> String {
        let mut micros = (self.frac * 1e6).round() as i64;
        let mut e = *self;
        if micros >= 1_000_000 {
            micros -= 1_000_000;
            e.sec += 1;
        }
        let c = Epoch {
            sec: e.sec,
            frac: 0.0,
        }
        .calendar();
        let mut out = format!(
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}",
            c.year, c.month, c.day, c.hour, c.minute, c.second as u32
        );
        if micros > 0 {
            let f = format!("{micros:06}");
            out.push('.');
            out.push_str(f.trim_end_matches('0'));
        }
        out.push('Z');
        out
    }

    /// Decimal year: Y + (seconds since Y-01-01T00:00Z) / (seconds in year Y).
    pub fn decimal_year(&self) -> f64 {
        let year = self.calendar().year;
        let start = (days_from_civil(year, 1, 1) - DAYS_1970_TO_2000) * DAY_S;
        let len = if is_leap(year) {
            366 * DAY_S
        } else {
            365 * DAY_S
        };
        year as f64 + ((self.sec - start) as f64 + self.frac) / len as f64
    }

    /// Greenwich mean sidereal time (IAU-82, Vallado eq. 3-47) in rad, in [0, 2π).
    pub fn gmst_rad(&self) -> f64 {
        let s = self.sec - 43_200; // seconds since J2000.0
        let days = s.div_euclid(DAY_S);
        // Seconds since the last 12:00 UTC = (876600·3600·T) mod 86400, taken exactly.
        let sod = s.rem_euclid(DAY_S) as f64 + self.frac;
        let t = (days as f64 + sod / DAY_S as f64) / 36_525.0;
        let gmst_s = 67_310.548_41 + sod + t * (8_640_184.812_866 + t * (0.093_104 - 6.2e-6 * t));
        let rad = gmst_s.rem_euclid(86_400.0) * (std::f64::consts::TAU / 86_400.0);
        if rad >= std::f64::consts::TAU {
            0.0
        } else {
            rad
        }
    }
}

impl fmt::Display for Epoch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_iso8601())
    }
}

impl std::str::FromStr for Epoch {
    type Err = TimeError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Epoch::parse_iso8601(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ep(s: &str) -> Epoch {
        Epoch::parse_iso8601(s).unwrap()
    }

    #[test]
    fn julian_dates_of_known_dates() {
        // Exact: these JDs are multiples of 1/2 and the representation is integral.
        assert_eq!(ep("2000-01-01T12:00:00Z").julian_date(), 2_451_545.0);
        assert_eq!(Epoch::J2000.julian_date(), 2_451_545.0);
        assert_eq!(ep("2000-01-01").julian_date(), 2_451_544.5);
        assert_eq!(ep("1858-11-17").julian_date(), 2_400_000.5); // MJD 0
        assert_eq!(ep("1970-01-01T00:00:00Z").julian_date(), 2_440_587.5);
        // Vallado example 3-4: 1996-10-26 14:20:00 UT1 = JD 2450383.09722222
        // (printed to 1e-8 d; f64 JD resolution is ~5e-10 d).
        assert!((ep("1996-10-26T14:20:00").julian_date() - 2_450_383.097_222_22).abs() < 1e-8);
    }

    #[test]
    fn gmst_vallado_example_3_5() {
        // Vallado ex. 3-5: 1992-08-20 12:14:00 UT1 -> GMST = 152.578787810 deg. Evaluating
        // eq. 3-47 in exact rational arithmetic gives 152.578787851657 deg; the book's
        // value is 4.2e-8 deg (7e-10 rad) lower because it rounds JD to one f64 (a naive
        // f64 evaluation reproduces 152.5787878105). So: 1e-9 deg against the exact value,
        // 5e-8 deg against the printed one.
        let g = ep("1992-08-20T12:14:00Z").gmst_rad().to_degrees();
        assert!((g - 152.578_787_851_657).abs() < 1e-9, "{g}");
        assert!((g - 152.578_787_810).abs() < 5e-8, "{g}");
    }

    #[test]
    fn gmst_reference_values() {
        // Independent implementation of the same formula; tolerance 1e-9 rad (its own
        // f64 rounding of T·8.6e6 s is ~1e-10 rad, far below this).
        let e = ep("2025-03-20T09:01:00Z");
        assert!(
            (e.gmst_rad() - 5.469_868_247_848_608).abs() < 1e-9,
            "{}",
            e.gmst_rad()
        );
        let e10 = e.plus_seconds(10.0);
        assert!(
            (e10.gmst_rad() - 5.470_597_459_429_953).abs() < 1e-9,
            "{}",
            e10.gmst_rad()
        );
    }

    #[test]
    fn gmst_reference_file() {
        // Every row of the shared reference file within 1e-9 rad (see gmst_reference_values).
        let (head, table) = crate::testdata::numeric_csv("reference_environment.csv");
        let it = crate::testdata::col(&head, "t_s");
        let ig = crate::testdata::col(&head, "gmst_rad");
        let e0 = ep("2025-03-20T09:01:00Z");
        let (mut worst, mut rows) = (0.0f64, 0);
        for f in &table {
            let mut d = e0.plus_seconds(f[it]).gmst_rad() - f[ig];
            d -= std::f64::consts::TAU * (d / std::f64::consts::TAU).round(); // wrap
            worst = worst.max(d.abs());
            rows += 1;
        }
        assert!(rows > 500, "{rows}");
        assert!(worst < 1e-9, "worst GMST residual {worst:e} rad");
        eprintln!("GMST: {rows} rows, worst residual {worst:e} rad");
    }

    #[test]
    fn gmst_advances_at_sidereal_rate() {
        // dGMST/dt = 2π(1.00273790935 + ...)/86400 rad/s; over 10 s the T² term is
        // negligible, so the 10 s increment must match to 1e-12 rad (f64 rounding).
        let e = ep("2025-03-20T09:01:00Z");
        let d = e.plus_seconds(10.0).gmst_rad() - e.gmst_rad();
        let rate =
            std::f64::consts::TAU / 86_400.0 * (1.0 + 8_640_184.812_866 / (86_400.0 * 36_525.0));
        assert!((d - 10.0 * rate).abs() < 1e-12, "{d}");
    }

    #[test]
    fn decimal_year_values() {
        // 2025-03-20T09:01Z: 78 days + 9 h 1 min into a 365-day year; exact to f64 rounding.
        let y = ep("2025-03-20T09:01:00Z").decimal_year();
        let expect = 2025.0 + (78.0 * 86_400.0 + 9.0 * 3600.0 + 60.0) / (365.0 * 86_400.0);
        assert!((y - expect).abs() < 1e-12, "{y}");
        assert!((y - 2025.21472793).abs() < 1e-8);
        assert_eq!(ep("2024-01-01").decimal_year(), 2024.0);
        // Leap year: 2024-07-02T00:00 is day 183 of 366 -> exactly .5.
        assert_eq!(ep("2024-07-02").decimal_year(), 2024.5);
    }

    #[test]
    fn plus_seconds_keeps_precision() {
        // 58 000 steps of 0.1 s must land within 1 µs of +5800 s (f64 step sums
        // would drift ~1e-9 s; a JD f64 would only resolve ~40 µs).
        let e0 = ep("2025-03-20T09:01:00Z");
        let e = e0.plus_seconds(5800.0);
        assert_eq!(e.to_iso8601(), "2025-03-20T10:37:40Z");
        let e1 = e0.plus_seconds(0.1).plus_seconds(-0.1);
        assert!(e1.seconds_since(&e0).abs() < 1e-15);
        let back = e0.plus_seconds(-0.25);
        assert_eq!(back.to_iso8601(), "2025-03-20T09:00:59.75Z");
        assert!((e.seconds_since(&e0) - 5800.0).abs() < 1e-12);
    }

    #[test]
    fn parse_forms_and_round_trip() {
        let a = ep("2025-03-20T09:01:00Z");
        assert_eq!(ep("2025-03-20T09:01:00"), a);
        assert_eq!(ep("2025-03-20T09:01:00+00:00"), a);
        assert_eq!(ep("2025-03-20T11:01:00+02:00"), a);
        assert_eq!(ep("2025-03-20 09:01:00z"), a);
        let f = ep("2025-03-20T09:01:00.125Z");
        assert_eq!(f.seconds_since(&a), 0.125);
        assert_eq!(f.to_iso8601(), "2025-03-20T09:01:00.125Z");
        assert_eq!(ep(&f.to_iso8601()), f);
        assert_eq!(ep("2024-02-29").to_iso8601(), "2024-02-29T00:00:00Z");
        let c = ep("1999-12-31T23:59:59.5Z").calendar();
        assert_eq!(
            (c.year, c.month, c.day, c.hour, c.minute, c.second),
            (1999, 12, 31, 23, 59, 59.5)
        );
        assert_eq!(
            "2000-01-01T12:00:00Z".parse::<Epoch>().unwrap(),
            Epoch::J2000
        );
    }

    #[test]
    fn parse_errors_quote_input() {
        for bad in [
            "2025-13-01",
            "2025-02-29",
            "2024-02-30T00:00:00Z",
            "2025-03-20T24:00:00Z",
            "2025-03-20T09:60:00Z",
            "2025-03-20T09:01:60Z",
            "2025-03-20T09:01Z",
            "2025-3-20",
            "20250320",
            "2025-03-20T09:01:00.Z",
            "2025-03-20T09:01:00UTC",
            "",
        ] {
            let err = Epoch::parse_iso8601(bad).unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains(&format!("{bad:?}")), "{msg}");
        }
        let msg = Epoch::parse_iso8601("2025-13-01").unwrap_err().to_string();
        assert!(msg.contains("month = 13"), "{msg}");
        assert!(Epoch::from_calendar(2025, 4, 31, 0, 0, 0.0).is_err());
    }
}
