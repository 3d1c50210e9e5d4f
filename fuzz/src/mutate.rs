//! Inputs for a decoder: mutations of valid inputs (the seeds), and now and then random bytes.
//! Each case is drawn from its own generator, seeded by (campaign seed, case number), so any case
//! of any campaign can be replayed alone.

/// SplitMix64: small, fast and good enough to pick mutations (no dependency for a test tool).
pub struct Stream(u64);

impl Stream {
    pub fn new(seed: u64) -> Stream {
        Stream(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n` > 0).
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }

    /// Uniform in `lo..=hi`.
    pub fn between(&mut self, lo: usize, hi: usize) -> usize {
        lo + self.below(hi - lo + 1)
    }

    pub fn one_in(&mut self, n: usize) -> bool {
        self.below(n) == 0
    }

    pub fn byte(&mut self) -> u8 {
        self.next_u64() as u8
    }
}

/// Integers that find length and offset bugs: zero, one, the edges of each width, and 2^40
/// (a length no input of this size can back).
const INTERESTING: [u64; 14] = [
    0,
    1,
    2,
    7,
    0x7f,
    0xff,
    0x7fff,
    0xffff,
    0x7fff_ffff,
    0xffff_ffff,
    1 << 32,
    1 << 40,
    i64::MAX as u64,
    u64::MAX,
];

/// Tokens spliced into text formats: numbers at the edges of what a parser accepts, and syntax.
const TOKENS: [&str; 26] = [
    "0",
    "-1",
    "-0",
    "1e308",
    "1e400",
    "-1e400",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "4294967296",
    "1099511627776",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999",
    "0.000000000000000000001",
    "null",
    "true",
    "[]",
    "{}",
    "\"\"",
    "\u{0}",
    "\u{feff}",
    "é",
    "\\",
    "\n",
];

/// The number of the generator of `case` in campaign `seed` (SplitMix64 of both).
pub fn case_seed(seed: u64, case: u64) -> u64 {
    let mut z = seed ^ case.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// One case's input: a seed mutated 1 to 8 times (15 in 16), or random bytes.
pub fn input(seeds: &[Vec<u8>], campaign_seed: u64, case: u64) -> Vec<u8> {
    let mut rng = Stream::new(case_seed(campaign_seed, case));
    if seeds.is_empty() || rng.one_in(16) {
        let len = rng.between(0, 512);
        return (0..len).map(|_| rng.byte()).collect();
    }
    let mut data = seeds[rng.below(seeds.len())].clone();
    for _ in 0..rng.between(1, 8) {
        mutate(&mut rng, &mut data, seeds);
    }
    data
}

fn span(rng: &mut Stream, len: usize) -> (usize, usize) {
    let start = rng.between(0, len);
    let max = (len - start).min(if rng.one_in(8) { len } else { 16 });
    (start, start + rng.between(0, max))
}

fn mutate(rng: &mut Stream, data: &mut Vec<u8>, seeds: &[Vec<u8>]) {
    let len = data.len();
    match rng.below(11) {
        0 if len > 0 => {
            let i = rng.below(len);
            data[i] ^= 1 << rng.below(8);
        }
        1 if len > 0 => {
            let i = rng.below(len);
            data[i] = rng.byte();
        }
        2 if len > 0 => {
            let i = rng.below(len);
            data[i] = *b"\0\xff\x7f\x80-\"<>{}[]\n,.:=e/"
                .get(rng.below(20))
                .unwrap_or(&0);
        }
        3 => {
            let value = INTERESTING[rng.below(INTERESTING.len())];
            let width = [1, 2, 4, 8][rng.below(4)];
            let bytes = if rng.one_in(2) {
                value.to_le_bytes()[..width].to_vec()
            } else {
                value.to_be_bytes()[8 - width..].to_vec()
            };
            let at = rng.between(0, len.saturating_sub(width));
            for (k, b) in bytes.into_iter().enumerate() {
                match data.get_mut(at + k) {
                    Some(slot) => *slot = b,
                    None => data.push(b),
                }
            }
        }
        4 => {
            let (a, b) = span(rng, len);
            data.drain(a..b);
        }
        5 => {
            let at = rng.between(0, len);
            let count = rng.between(1, 16);
            let bytes: Vec<u8> = (0..count).map(|_| rng.byte()).collect();
            data.splice(at..at, bytes);
        }
        6 => {
            let (a, b) = span(rng, len);
            let chunk = data[a..b].to_vec();
            let at = rng.between(0, len);
            data.splice(at..at, chunk);
        }
        7 => data.truncate(rng.between(0, len)),
        8 => {
            let other = &seeds[rng.below(seeds.len())];
            let (cut, from) = (rng.between(0, len), rng.between(0, other.len()));
            data.truncate(cut);
            data.extend_from_slice(&other[from..]);
        }
        9 => {
            let token = TOKENS[rng.below(TOKENS.len())].as_bytes();
            let at = rng.between(0, len);
            data.splice(at..at, token.iter().copied());
        }
        _ => replace_number(rng, data),
    }
}

/// Replaces one run of digits (a number in a text format) with a token.
fn replace_number(rng: &mut Stream, data: &mut Vec<u8>) {
    let digits: Vec<usize> = (0..data.len())
        .filter(|&i| data[i].is_ascii_digit() && (i == 0 || !data[i - 1].is_ascii_digit()))
        .collect();
    if digits.is_empty() {
        return;
    }
    let start = digits[rng.below(digits.len())];
    let end = (start..data.len())
        .find(|&i| !data[i].is_ascii_digit())
        .unwrap_or(data.len());
    let token = TOKENS[rng.below(16)].as_bytes();
    data.splice(start..end, token.iter().copied());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_case_is_a_pure_function_of_its_seed_and_number() {
        let seeds = vec![b"{\"trials\": 25, \"seed\": 7}".to_vec(), vec![0u8; 40]];
        for case in 0..200 {
            assert_eq!(input(&seeds, 3, case), input(&seeds, 3, case));
        }
        let distinct: std::collections::HashSet<Vec<u8>> =
            (0..200).map(|case| input(&seeds, 3, case)).collect();
        assert!(
            distinct.len() > 150,
            "{} distinct inputs of 200",
            distinct.len()
        );
    }
}
