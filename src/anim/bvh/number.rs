//! Stage 4: one number token → `f32`. First the plain version, [`plain_prefix`] (the standard
//! library), then [`fast_prefix`], which the motion loop uses and the tests compare with it.

use super::tokens::is_space;

/// Why a token is not a value.
#[derive(Debug, PartialEq)]
pub(super) enum NumberError {
    NotANumber,
    NonFinite,
}

/// Exact powers of ten representable in an f64 (10^22 is the largest).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The plain version: the number at the start of `b`, which ends at white space or the end of
/// `b`, read by the standard library; returns the value and the bytes it took. `None` when it is
/// not a number (the caller then explains) or not a finite `f32`.
///
/// The value is the decimal rounded to the nearest `f64`, then to `f32` — the rule every
/// reader of these files (and [`fast_prefix`]) follows.
pub(super) fn plain_prefix(b: &[u8]) -> Option<(f32, usize)> {
    let len = b.iter().position(|&c| is_space(c)).unwrap_or(b.len());
    let text = std::str::from_utf8(&b[..len]).ok()?;
    // The standard library also reads "inf", "nan" and "infinity"; a motion value must be a
    // finite number, and the `is_finite` check below refuses those with the out-of-range ones.
    let v = text.parse::<f64>().ok()? as f32;
    v.is_finite().then_some((v, len))
}

/// The fast version of [`plain_prefix`], with the same results bit for bit (tested): the motion
/// block is most of every file, and this is most of its time.
///
/// The common case is Clinger's: a decimal mantissa below 2^53 times a power of ten of at most 22
/// is exact in f64, so one multiply or divide gives the correctly rounded value. Longer
/// spellings fall back to the standard library, which is always correct.
#[inline(always)]
pub(super) fn fast_prefix(b: &[u8]) -> Option<(f32, usize)> {
    let n = b.len();
    let mut i = 0;
    let negative = n > 0 && b[0] == b'-';
    if n > 0 && (b[0] == b'-' || b[0] == b'+') {
        i = 1;
    }
    // Up to 19 digits cannot overflow a u64; count them all, leading zeros included.
    let mut mantissa: u64 = 0;
    let int_start = i;
    i = digits(b, i, &mut mantissa);
    let mut ndigits = i - int_start;
    let mut exp10: i64 = 0;
    if i < n && b[i] == b'.' {
        i += 1;
        let frac_start = i;
        i = digits(b, i, &mut mantissa);
        exp10 = -((i - frac_start) as i64);
        ndigits += i - frac_start;
    }
    if ndigits == 0 {
        return None;
    }
    if i < n && (b[i] | 0x20) == b'e' {
        i += 1;
        let mut exp_negative = false;
        if i < n && (b[i] == b'-' || b[i] == b'+') {
            exp_negative = b[i] == b'-';
            i += 1;
        }
        let exp_start = i;
        let mut e: i64 = 0;
        while i < n && b[i].is_ascii_digit() {
            e = (e * 10 + (b[i] - b'0') as i64).min(1_000_000);
            i += 1;
        }
        if i == exp_start {
            return None;
        }
        exp10 += if exp_negative { -e } else { e };
    }
    if i < n && !is_space(b[i]) {
        return None;
    }
    if ndigits <= 19 && mantissa < (1 << 53) && (-22..=22).contains(&exp10) {
        let m = mantissa as f64;
        let value = if exp10 < 0 {
            to_f32_dividing(m, (-exp10) as usize)
        } else {
            (m * POW10[exp10 as usize]) as f32
        };
        // No finiteness check here: |value| ≤ 2^53 · 10^22 ≈ 9.0e37 lies inside f32's range
        // (3.4e38).
        return Some((if negative { -value } else { value }, i));
    }
    // Rare: long mantissas or large exponents.
    let text = std::str::from_utf8(&b[..i]).ok()?;
    let value = text.parse::<f64>().ok()?.abs();
    let value = if negative { -value } else { value };
    let v = value as f32;
    if !v.is_finite() {
        return None;
    }
    Some((v, i))
}

/// `m / 10^k` rounded to the nearest f64 and then to f32 — what the standard library gives —
/// for `m < 2^53`, `k ≤ 22`, without a divide in the common case.
///
/// A divide takes several times as long as a multiply, and it is the slowest step of a whole
/// number. Multiplying by the f64 nearest `10^-k` instead is off from the correctly rounded
/// quotient by at most three f64 units in the last place (the reciprocal and the product each
/// round once). That error can only change the f32 result when the product lies that close to
/// a point halfway between two f32s — where the 29 bits that the conversion to f32 drops read
/// `1000...0` give or take a few. Then, about once in ten million values, this divides after
/// all; everywhere else both roundings land on the same f32. (The tests compare it with the
/// standard library on such halfway spellings too.)
#[inline]
fn to_f32_dividing(m: f64, k: usize) -> f32 {
    /// The bits of an f64 mantissa that rounding to f32 drops (52 − 23), and their halfway point.
    const DROPPED: u64 = (1 << 29) - 1;
    const HALFWAY: u64 = 1 << 28;
    let p = m * RECIP10[k];
    let dropped = p.to_bits() & DROPPED;
    if dropped.abs_diff(HALFWAY) <= 8 {
        return (m / POW10[k]) as f32;
    }
    p as f32
}

/// The f64 nearest to `10^-k`, for [`to_f32_dividing`].
const RECIP10: [f64; 23] = [
    1e0, 1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14,
    1e-15, 1e-16, 1e-17, 1e-18, 1e-19, 1e-20, 1e-21, 1e-22,
];

/// Appends the run of decimal digits starting at `b[i]` to `mantissa` (wrapping: the caller
/// counts digits and takes the slow path past 19) and returns where the run ends.
///
/// Eight bytes at a time where the buffer allows ("SWAR": SIMD within a register): find the
/// first non-digit with one mask and `trailing_zeros`, and turn up to eight digits into a
/// number with three multiplies. A byte-by-byte loop mispredicts its exit once per number,
/// because motion values vary in length; this has no loop for the common case.
#[inline]
fn digits(b: &[u8], mut i: usize, mantissa: &mut u64) -> usize {
    while let Some(chunk) = b.get(i..i + 8) {
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(chunk);
        // Digits become 0..9; anything else has its high bit set after adding 0x76, or had it
        // set already. A carry only runs towards later bytes, past the first non-digit.
        let x = u64::from_le_bytes(bytes) ^ 0x3030_3030_3030_3030;
        let non_digit = (x.wrapping_add(0x7676_7676_7676_7676) | x) & 0x8080_8080_8080_8080;
        let count = (non_digit.trailing_zeros() / 8) as usize;
        if count == 0 {
            return i;
        }
        // Keep the first `count` bytes, moved to the top so the rest read as leading zeros,
        // then combine pairs, quads and octets (the first byte is the most significant digit).
        let mut v = x << (8 * (8 - count));
        v = (v.wrapping_mul(10) + (v >> 8)) & 0x00FF_00FF_00FF_00FF;
        v = (v.wrapping_mul(100) + (v >> 16)) & 0x0000_FFFF_0000_FFFF;
        v = (v.wrapping_mul(10000) + (v >> 32)) & 0xFFFF_FFFF;
        *mantissa = mantissa.wrapping_mul(POW10_U64[count]).wrapping_add(v);
        i += count;
        if count < 8 {
            return i;
        }
    }
    while i < b.len() {
        let d = b[i].wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        *mantissa = mantissa.wrapping_mul(10).wrapping_add(d as u64);
        i += 1;
    }
    i
}

const POW10_U64: [u64; 9] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
];

/// A whole token as an f64 (hierarchy numbers, the frame time, and explaining a bad value).
pub(super) fn parse_f64(t: &[u8]) -> Result<f64, NumberError> {
    let text = std::str::from_utf8(t).map_err(|_| NumberError::NotANumber)?;
    // Rust's parser accepts "inf", "nan" and "infinity": catch those as non-finite, not as words.
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && (v as f32).is_finite() => Ok(v),
        Ok(_) => Err(NumberError::NonFinite),
        Err(_) => Err(NumberError::NotANumber),
    }
}

/// A whole token as a finite f32.
pub(super) fn parse_f32(t: &[u8]) -> Result<f32, NumberError> {
    if let Some((v, len)) = fast_prefix(t) {
        if len == t.len() {
            return Ok(v);
        }
    }
    parse_f64(t).map(|v| v as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_spellings() {
        for (s, v) in [
            (".0083333", 0.0083333f32),
            ("2.03E-016", 2.03e-16),
            ("-0", -0.0),
            ("1e+02", 100.0),
            ("+5.", 5.0),
            ("-12.345678", -12.345678),
            ("0.000000000000000000000000001", 1e-27),
            ("123456789012345678901234", 1.2345679e23),
        ] {
            assert_eq!(parse_f32(s.as_bytes()), Ok(v), "{s}");
        }
        assert!(parse_f32(b"-0").unwrap().is_sign_negative());
        assert_eq!(parse_f32(b"nan"), Err(NumberError::NonFinite));
        assert_eq!(parse_f32(b"inf"), Err(NumberError::NonFinite));
        assert_eq!(parse_f32(b"1e999"), Err(NumberError::NonFinite));
        assert_eq!(parse_f32(b"1e39"), Err(NumberError::NonFinite));
        assert_eq!(parse_f32(b"abc"), Err(NumberError::NotANumber));
        assert_eq!(parse_f32(b"1.2.3"), Err(NumberError::NotANumber));
        assert_eq!(parse_f32(b"e5"), Err(NumberError::NotANumber));
        assert_eq!(parse_f32(b"."), Err(NumberError::NotANumber));
    }

    #[test]
    fn digit_runs_of_every_length_and_position() {
        for int_len in 0..21 {
            for frac_len in 0..21 {
                if int_len + frac_len == 0 {
                    continue;
                }
                let int: String = (0..int_len)
                    .map(|k| char::from(b'1' + (k % 9) as u8))
                    .collect();
                let frac: String = (0..frac_len)
                    .map(|k| char::from(b'9' - (k % 9) as u8))
                    .collect();
                let text = if frac_len > 0 {
                    format!("{int}.{frac}")
                } else {
                    int
                };
                let want = text.parse::<f64>().unwrap() as f32;
                // Alone (the buffer ends with the number) and followed by more text.
                assert_eq!(parse_f32(text.as_bytes()), Ok(want), "{text}");
                let padded = format!("{text} 1.5 2.5 3.5");
                let (v, len) = fast_prefix(padded.as_bytes()).unwrap();
                assert_eq!((v, len), (want, text.len()), "{padded}");
            }
        }
    }

    /// Spellings at the edges: signs, missing parts, exponents, long mantissas, the f32 range,
    /// words the standard library reads as numbers.
    const EDGE_SPELLINGS: &[&str] = &[
        "0",
        "-0",
        "+0",
        "0.0",
        "-0.0",
        ".5",
        "-.5",
        "+.5",
        "5.",
        "-5.",
        "1.e5",
        "1e5",
        "1E5",
        "1e+5",
        "1e-5",
        "1e",
        "1e+",
        "e1",
        ".",
        "-",
        "+",
        "+-1",
        "--1",
        "1..2",
        "1.2.3",
        "0x10",
        "1_000",
        "inf",
        "-inf",
        "Infinity",
        "nan",
        "NaN",
        "1e38",
        "3.4028235e38",
        "3.4028236e38",
        "3.5e38",
        "-3.4028235e38",
        "1e39",
        "1e-45",
        "1e-46",
        "1.4e-45",
        "7e-46",
        "1e-400",
        "1e999",
        "-1e999",
        "1e1000000000000",
        "0e999",
        "-0e999",
        "00000000000000000000001",
        "123456789012345678901234567890",
        "0.1234567890123456789012345678",
        "9007199254740993",
        "9007199254740992.5",
        "18446744073709551616",
        "2.03E-016",
        ".0083333",
        "-12.345678",
        "16777217",
        "0.000000000000000000000000001",
        "1.00000005960464477539",
        "1.0000000596046447753906251",
        "33554431",
        "4.35e-7",
        "12.5abc",
        "1,5",
        "١",
        "1\u{a0}",
    ];

    #[test]
    fn fast_and_plain_agree_on_edge_spellings() {
        for s in EDGE_SPELLINGS {
            let plain = plain_prefix(s.as_bytes()).map(|(v, n)| (v.to_bits(), n));
            let fast = fast_prefix(s.as_bytes()).map(|(v, n)| (v.to_bits(), n));
            assert_eq!(fast, plain, "{s:?}");
            // Followed by more values, as in a motion row.
            let row = format!("{s} 1.5\t2\r\n");
            let plain = plain_prefix(row.as_bytes()).map(|(v, n)| (v.to_bits(), n));
            let fast = fast_prefix(row.as_bytes()).map(|(v, n)| (v.to_bits(), n));
            assert_eq!(fast, plain, "{row:?}");
        }
    }

    #[test]
    fn the_reciprocal_multiply_rounds_as_the_divide_near_f32_halfway_points() {
        // Decimals of 16 digits within a few f64 ulps of a point halfway between two f32s
        // (16 digits near 1 step by 1e-15, about 4.5 f64 ulps): where multiplying by 10^-k
        // could round the other way, so the divide is taken. Built from exact halfway points
        // `(2f + 1) · 2^-(e + 1)`, written with 16 significant digits, then nudged by one in
        // the last digit either way.
        let mut tried = 0;
        for e in [1i32, 4, 10, 17, 24, 40] {
            for f in [1u64 << 23, (1 << 23) + 1, 12_345_677, (1 << 24) - 1] {
                let halfway = (2 * f + 1) as f64 / 2f64.powi(e + 1);
                let text = format!("{halfway:.15e}");
                let (digits, exp) = text.split_once('e').unwrap();
                let m: i64 = digits.replace('.', "").parse().unwrap();
                let exp: i32 = exp.parse().unwrap();
                for nudge in [-1i64, 0, 1] {
                    let t = format!("{}e{}", m + nudge, exp - 15);
                    let plain = plain_prefix(t.as_bytes()).map(|(v, n)| (v.to_bits(), n));
                    let fast = fast_prefix(t.as_bytes()).map(|(v, n)| (v.to_bits(), n));
                    assert_eq!(fast, plain, "{t}");
                    tried += 1;
                }
            }
        }
        assert_eq!(tried, 72);
        for t in [
            "1.000000059604645",
            "1.000000059604644",
            "0.5000000298023224",
        ] {
            let plain = plain_prefix(t.as_bytes()).map(|(v, n)| (v.to_bits(), n));
            let fast = fast_prefix(t.as_bytes()).map(|(v, n)| (v.to_bits(), n));
            assert_eq!(fast, plain, "{t}");
        }
    }

    #[test]
    fn to_f32_dividing_is_the_divide() {
        // Every exponent, mantissas of every size and many bit patterns, against m / 10^k.
        let mut x: u64 = 0x2545F4914F6CDD1D;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let m = (x >> (11 + (x % 40))) as f64;
            let k = (x >> 58) as usize % 23;
            let want = (m / POW10[k]) as f32;
            assert_eq!(
                to_f32_dividing(m, k).to_bits(),
                want.to_bits(),
                "{m} / 1e{k}"
            );
        }
    }

    #[test]
    fn fast_path_matches_plain() {
        // Every value the fast path takes must round exactly like the standard library.
        let mut x: u64 = 0x9E3779B97F4A7C15;
        for _ in 0..20000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = (x % 2_000_000_000) as f64 / 10f64.powi((x >> 40) as i32 % 9) - 1000.0;
            let s = format!("{v}");
            let ours = parse_f32(s.as_bytes()).unwrap();
            let std: f32 = s.parse::<f64>().unwrap() as f32;
            assert_eq!(ours.to_bits(), std.to_bits(), "{s}");
            // And in the spellings exporters use: fixed decimals, exponents.
            for t in [
                format!("{v:.6}"),
                format!("{v:e}"),
                format!("{:.3E}", v * 1e-9),
            ] {
                let plain = plain_prefix(t.as_bytes()).map(|(v, n)| (v.to_bits(), n));
                let fast = fast_prefix(t.as_bytes()).map(|(v, n)| (v.to_bits(), n));
                assert_eq!(fast, plain, "{t}");
            }
        }
    }
}
